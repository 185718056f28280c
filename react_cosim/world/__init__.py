"""The road world, shared by every process: planar geometry, lane paths, the SUMO network and
buildings parser, and seeded random streams.

Bottom layer: imports nothing else of the project; pure (numpy and the standard library only).
"""
