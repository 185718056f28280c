"""The ego-vehicle role: onboard view in, planned trajectory out (see ``vehicle.process``).

``vehicle.nominal`` is the nominal AD stack (pure numpy), ``vehicle.process`` the Zenoh loop.
"""
