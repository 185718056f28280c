"""The ego-vehicle role, which runs in its own process (``react-cosim vehicle``) or in-process.

``agent`` orchestrates one ego per episode: alert validation (``v2x``), the nominal AD stack
(``nominal``), the planner registry (``planners``), REACT (``react/``: context, prompt, BEV, RTF,
backends) and training-sample recording (``recorder``); ``process`` is its Zenoh loop; ``vlm/`` is
the model runtime (torch and transformers are imported there only).

May import ``react_cosim.world``, ``.scenario``, ``.wire`` and ``.report``; never
``react_cosim.sim`` or ``react_cosim.rsu``.

The folder stays at the top level of the checkout and installs as ``react_cosim.vehicle``
(``package-dir`` in pyproject.toml). From the repository root it is also importable as plain
``vehicle``, which would load every module (and the planner registry) a second time: that name is
refused.
"""
if __name__ != "react_cosim.vehicle":
    raise ImportError(f"the package {__name__!r} is react_cosim.vehicle: import react_cosim.vehicle (the folder "
                      f"vehicle/ is installed under the project's name; reinstall with pip install -e . if that fails)")
