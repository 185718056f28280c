"""The roadside-unit role, which runs in its own process (``react-cosim rsu``) or in-process:
incident detection (``detector``), DENM building and signing (``station``), its Zenoh loop
(``process``).

May import ``react_cosim.world``, ``.scenario``, ``.wire`` and ``.report``; never
``react_cosim.sim`` or ``vehicle``.
"""
