"""REACT inside the ego process: data structuring (``backends``: context, lane view, the
``alert_brake`` and ``rule`` backends), the aligned prompt (``prompt``), the two-frame BEV raster
(``bev``, the only opencv user) and Residual Trajectory Fusion (``rtf``). Pure: no libsumo,
zenoh, torch or transformers.
"""
