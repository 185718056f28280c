"""The sim host process: owns libsumo for one episode at a time and runs the lockstep.

``adapter`` is the only module that imports libsumo / traci; everything else here works through
its named queries and commands (``fake`` is a SUMO-free stand-in for unit tests). ``host`` runs
the loop, ``observe`` builds what each participant may see, ``crash_engine`` stages incidents,
``channel`` and ``attackers`` model the radio, ``links`` talks to participants over Zenoh.

May import ``world``, ``scenario``, ``wire`` and ``report``; never ``vehicle`` or ``rsu``.
"""
