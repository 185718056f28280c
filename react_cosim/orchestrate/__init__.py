"""The composition root (layer 5, sim process): wires the sim host to its participants and runs
episodes. Every way of running an episode goes through ``compose.compose_episode``: ``run``
(``react-cosim run``/``sim``), the study workers (``study.worker``), replays (``replay``) and
the checks of imported networks.

* ``compose``: a run's ``Configuration`` (resolved planners, identity with the VLM weights'
  hashes) and ``compose_episode``;
* ``options``: ``RunOptions``, the frozen options of one ``run``;
* ``run``: ``run(RunOptions)`` and ``run_paired`` (seeds one after the other, results written);
* ``connect``: the participants' link of a run (in-process, or Zenoh with spawned or joined roles);
* ``links``: the in-process and null links (``sim.participants.ParticipantLink``);
* ``processes``: the spawned ego and RSU processes (``RoleProcesses``);
* ``service``: the planner service's lifecycle (``planner_service``, ``ServiceWatch``);
* ``progress``: the status line per episode;
* ``replay``: rerun an episode of a run folder from its kept files.

Nothing is imported here: a caller imports the module it needs (some load Zenoh).
"""
