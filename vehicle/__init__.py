"""The ego-vehicle role, which runs in its own process (``react-cosim vehicle``) or in-process.

``agent`` orchestrates one ego per episode: alert validation (``v2x``), the nominal AD stack
(``nominal``), the planner registry (``planners``), REACT (``react/``: context, prompt, BEV, RTF,
backends) and training-sample recording (``recorder``); ``process`` is its Zenoh loop; ``vlm/`` is
the model runtime (torch and transformers are imported there only).

May import ``react_cosim.world``, ``.scenario``, ``.wire`` and ``.report``; never
``react_cosim.sim`` or ``rsu``.
"""
