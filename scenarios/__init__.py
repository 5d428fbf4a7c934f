"""The shipped scenario files, installed as the package data of ``sasaki.scenarios``
(:data:`sasaki.scenario.BUILTIN` reads them by name: ``waypoints.toml`` is ``waypoints``)."""
