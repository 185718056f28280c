"""Bring your own roads: networks imported from OpenStreetMap or SUMO for scenarios."""
