"""Packaged scenario files, installed as ``react_cosim.scenarios`` (package data; no code)."""
