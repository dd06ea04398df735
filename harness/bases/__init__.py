"""The frozen bases (`base=<name>`): one module or package each, registering itself in
harness.kernel.catalog.BASES when discovered (the API they implement is
harness.runtime.episode.base_api.BasePolicy). Adding a base is adding one module here."""
