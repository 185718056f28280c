"""The roadside-unit role, which runs in its own process (``react-cosim rsu``) or in-process:
incident detection (``detector``), DENM building and signing (``station``), its Zenoh loop
(``process``).

May import ``react_cosim.world``, ``.scenario``, ``.wire`` and ``.report``; never
``react_cosim.sim`` or ``react_cosim.vehicle``.

The folder stays at the top level of the checkout and installs as ``react_cosim.rsu``
(``package-dir`` in pyproject.toml). From the repository root it is also importable as plain
``rsu``, which would load every module a second time: that name is
refused.
"""
if __name__ != "react_cosim.rsu":
    raise ImportError(f"the package {__name__!r} is react_cosim.rsu: import react_cosim.rsu (the folder "
                      f"rsu/ is installed under the project's name; reinstall with pip install -e . if that fails)")
