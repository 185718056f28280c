"""A tiny REACT planner plug-in for react-cosim (see ``planner``)."""
__version__ = "0.1.0"
