"""Campaigns: many randomised simulated missions, on this machine (a process pool) or a Dask
cluster, with the robot's invariants checked on every run and the results in Parquet tables.

``spec`` reads and validates the campaign file and draws each run's mission, scenario and pad
script from its seed; ``execute`` runs one and checks the invariants; ``engine`` runs them all
(resumable) and writes the tables; ``report`` summarises a finished campaign."""
