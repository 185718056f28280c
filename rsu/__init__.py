"""The roadside-unit role: incident detection (``detector``), signed DENM alerts (``station``), process (``process``)."""
