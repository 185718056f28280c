"""REACT inside the ego process: data structuring (``backends``: context, lane view, the
``alert_brake`` and ``rule`` backends), the aligned prompt (``prompt``), the two-frame BEV raster
(``bev``, the only opencv user) and Residual Trajectory Fusion (``rtf``). Runs in the ego
process. May import ``react_cosim.world``, ``.scenario``, ``.wire`` and ``.report``; pure: no
libsumo, zenoh, torch or transformers.
"""
