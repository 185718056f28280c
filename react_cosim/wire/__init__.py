"""What travels between processes: JSON messages and their named rows, Zenoh key names, the
DENM-style alert codec, Ed25519 signing, the Zenoh session (``zsession``, the only zenoh
importer) and the participant loop that runs inside the ego and RSU processes.

May import ``react_cosim.world`` and ``react_cosim.scenario``; pure except ``zsession`` and
``participant``.
"""
