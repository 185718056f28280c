"""The roadside-unit role (incident detection, signed hazard alerts). Not implemented yet: issue #3."""
