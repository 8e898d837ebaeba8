"""What a DEM run cost, from its processed provenance: core-hours."""


def core_hours(provenance):
    """Core-hours of a processed run: its ``campaign.cpu_time_s`` (LAMMPS's loop time summed
    over ranks, jobs.lammps_loop_time: already core-seconds), or without it the wall time
    times the run's ``cores``, / 3600.

    Parameters
    ----------
    provenance : dict
        A processed case's provenance (``cores``, ``wall_time_s`` s, ``campaign.cpu_time_s``).

    Returns
    -------
    float
        Core-hours (0 when neither time is recorded).
    """
    cpu = (provenance.get("campaign") or {}).get("cpu_time_s")
    if cpu:
        return cpu / 3600.0
    return (provenance.get("wall_time_s") or 0.0) * provenance.get("cores", 1) / 3600.0
