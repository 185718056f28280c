"""REACT co-simulation: libsumo + Zenoh closed loop for V2X hazard alerts and on-board planners.

Pure modules (no libsumo, zenoh, torch or transformers): ``scenario``, ``conditions``, ``geometry``,
``messages``, ``keys``, ``metrics``, ``results``, ``seeds``. ``sumo_adapter`` is the only libsumo
importer and ``zsession`` the only zenoh importer.
"""

__version__ = "0.1.0"
