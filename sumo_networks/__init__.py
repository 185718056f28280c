"""Packaged SUMO networks, installed as ``react_cosim.sumo_networks`` (package data; ``build.py``
regenerates them from their plain-XML sources)."""
