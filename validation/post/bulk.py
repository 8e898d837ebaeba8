"""Homogeneous simple shear: the material's μ(I) and φ(I) from a run of in.simple_shear.

The bulk values come from LAMMPS's own computes, written to thermo.csv (the box is
triclinic, and its dumps are not profiled): the pressure tensor with the streaming velocity
removed (compute temp/profile, 10 bins along y), the box volume fraction, and the tilt xy.
They are block-averaged over a steady strain window. Units: stresses in ρgd (ρ = φu ρp,
φu from the run's provenance, rheo_model.units), shear rates in √(g/d), I = γ̇ d / √(σyy/ρp).

    result = bulk_run("runs/simple_p17.45_I0.01", from_step=200000)
    result.mu, result.mu_err, result.I
"""
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from dem_inputs.engine import monitor, rundir
from dem_inputs.engine.monitor import block_means
from dem_inputs.geometries import geometry_of
from rheo_model.units import RHO_P, from_lammps_stress
from validation.post.dumps import read_provenance
from validation.post.profiles import block_error

N_BLOCKS = 8
"""Blocks of the strain window for the error bars (dem_inputs.engine.monitor's STEADY_BLOCKS)."""
LINEARITY_TOL = 0.1
"""Largest deviation of the mean velocity profile from its straight line, as a fraction of
the velocity difference across the box, for the shear to count as homogeneous (no band)."""
PRESSURE_TOL = 0.05
"""Largest relative deviation of the window's mean σyy from the requested p0 for a
pressure-controlled box to count as holding p0. Held every step, the block means of σyy
scatter by ~1 % of p0 (rows: 1.5-3.5 % rms at I = 0.01-0.2); a box that never reached p0
(compaction cut short: σyy ~ 0.001 p0) misses by ~100 %."""


@dataclass(frozen=True)
class BulkResult:
    """Steady homogeneous simple shear, block-averaged over `strain_window`.

    I, I_err: inertial number γ̇ d/√(σyy/ρp) from the measured shear rate (tilt rate / ly);
    mu, mu_err: τxy/σyy; phi, phi_err: volume fraction of the box (the drawn grains'
    volume / box volume);
    pressure, pressure_err: σyy, ρgd (the gradient direction's normal stress);
    control: "pressure" (σyy held at p0) or "volume" (constant volume);
    pressure_target: p0, ρgd (None under volume control); pressure_reached: the mean σyy
    within PRESSURE_TOL of p0 (always True under volume control);
    normal_stresses: [σxx, σyy, σzz], ρgd; shear_rate, shear_rate_requested: √(g/d);
    strain_window: [start, end], shear strain from the start of the sheared stage;
    profile_shear_rate: slope of the mean vx(y), √(g/d); profile_deviation: largest
    deviation of vx(y) from its line / (γ̇ ly); homogeneous: profile_deviation <=
    LINEARITY_TOL; stiffness: kn/(σyy d); n_blocks; steps: (first, last).

    The errors ``*_err`` are standard errors over the N_BLOCKS block means of the window.
    ``n_blocks`` is N_BLOCKS; ``steps`` are LAMMPS timesteps: the window's first step
    (``from_step``) and the step of the last thermo row.
    """
    I: float
    I_err: float
    mu: float
    mu_err: float
    phi: float
    phi_err: float
    pressure: float
    pressure_err: float
    control: str
    pressure_target: object
    pressure_reached: bool
    normal_stresses: list
    shear_rate: float
    shear_rate_requested: float
    strain_window: list
    profile_shear_rate: float
    profile_deviation: float
    homogeneous: bool
    stiffness: float
    n_blocks: int
    steps: tuple

    def to_dict(self):
        """Every field by name, for bulk.json.

        Returns
        -------
        dict
            The fields, in the units above.
        """
        return asdict(self)


def unwrapped_tilt(rows):
    """The tilt xy with the box flips (jumps of ±lx at |xy| = lx/2) undone, d.

    Parameters
    ----------
    rows : dict of str to numpy.ndarray
        Thermo columns of in.simple_shear, with ``xy`` and ``lx`` (d).

    Returns
    -------
    numpy.ndarray
        The unwrapped tilt per thermo row, d.
    """
    jumps = np.round(np.diff(rows["xy"]) / rows["lx"][1:])
    return rows["xy"] + np.concatenate([[0.0], -np.cumsum(jumps) * rows["lx"][1:]])


def measured_shear_rate(rows):
    """γ̇ per thermo row from the tilt: d(xy)/dt / ly, √(g/d).

    Parameters
    ----------
    rows : dict of str to numpy.ndarray
        Thermo columns with ``xy``, ``lx``, ``ly`` (d) and ``time`` (√(d/g)).

    Returns
    -------
    numpy.ndarray
        γ̇ per row (numpy.gradient of the unwrapped tilt over time), √(g/d).
    """
    return np.gradient(unwrapped_tilt(rows), rows["time"]) / rows["ly"]


def strain_series(rows):
    """Shear strain since the start of the sheared stage, per thermo row (trapezoid
    integral of the measured shear rate over time).

    Parameters
    ----------
    rows : dict of str to numpy.ndarray
        Thermo columns with ``xy``, ``lx``, ``ly`` (d) and ``time`` (√(d/g)); the first
        row is the start of the sheared stage (in.simple_shear resets the step to 0 there).

    Returns
    -------
    numpy.ndarray
        The strain per row (dimensionless), 0 at the first row.
    """
    rate = measured_shear_rate(rows)
    return np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(rows["time"]))])


def velocity_profile(path, from_step):
    """(y, vx): the Ncount-weighted streaming velocity over the profile blocks after
    `from_step` (validation.post.insitu.read_insitu), with y as a fraction of ly (compute
    chunk/atom bin/1d y ... units reduced).

    Parameters
    ----------
    path : str or pathlib.Path
        The run's profile.chunk.
    from_step : int
        LAMMPS timestep; the outputs after it are averaged.

    Returns
    -------
    y : numpy.ndarray
        Bin centres, fractions of ly.
    vx : numpy.ndarray
        Mean vx per bin, √(gd).

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    ValueError
        If the file is not a fix ave/chunk file or holds no output after `from_step`.
    """
    from validation.post.insitu import read_insitu

    profile = read_insitu(path, from_step + 1, n_blocks=1)
    return profile.z, profile.u


def bulk_values(rows, params, from_step):
    """The block averages of a thermo series (dict of arrays) from `from_step` on.

    Parameters
    ----------
    rows : dict of str to numpy.ndarray
        Thermo columns of in.simple_shear (thermo.csv): ``step``, ``time`` (√(d/g)), the
        pressure tensor ``pxx``, ``pyy``, ``pzz``, ``pxy`` (LAMMPS stresses, m g/d²),
        ``phi``, and ``lx``, ``ly``, ``xy`` (d).
    params : dict
        The run's deck variables, with ``phi`` (φu of the stress unit) and ``kn`` (m g/d).
    from_step : int
        First LAMMPS timestep of the window.

    Returns
    -------
    dict
        BulkResult's ``I``, ``I_err``, ``mu``, ``mu_err``, ``phi``, ``phi_err``,
        ``pressure``, ``pressure_err``, ``normal_stresses`` (ρgd, ρ = φu ρp),
        ``shear_rate`` (√(g/d)), ``strain_window`` and ``stiffness``.

    Raises
    ------
    ValueError
        If fewer than 2 N_BLOCKS thermo rows lie in the window.
    """
    rate, strain = measured_shear_rate(rows), strain_series(rows)
    window = rows["step"] >= from_step
    if window.sum() < 2 * N_BLOCKS:
        raise ValueError(f"only {window.sum()} thermo rows after step {from_step}: at least "
                         f"{2 * N_BLOCKS} are needed for {N_BLOCKS} blocks")
    tau, syy = block_means(-rows["pxy"][window], N_BLOCKS), block_means(rows["pyy"][window], N_BLOCKS)
    gdot = block_means(rate[window], N_BLOCKS)
    mu, inertial = tau / syy, gdot / np.sqrt(syy / RHO_P)
    phi = block_means(rows["phi"][window], N_BLOCKS)
    err = lambda v: float(block_error(v[:, None])[0])
    stresses = [float(from_lammps_stress(rows[k][window].mean(), params["phi"])) for k in ("pxx", "pyy", "pzz")]
    return {"I": float(inertial.mean()), "I_err": err(inertial), "mu": float(mu.mean()),
            "mu_err": err(mu), "phi": float(phi.mean()), "phi_err": err(phi),
            "pressure": stresses[1], "pressure_err": err(from_lammps_stress(syy, params["phi"])), "normal_stresses": stresses,
            "shear_rate": float(gdot.mean()),
            "strain_window": [float(strain[window][0]), float(strain[window][-1])],
            "stiffness": float(params["kn"] / rows["pyy"][window].mean())}


def bulk_run(path, from_step=None):
    """BulkResult of a simple-shear run directory, over the steps from `from_step` (default:
    the runner's steady window; ValueError if the run did not reach steady state).

    Parameters
    ----------
    path : str or pathlib.Path
        The run directory (provenance.json, thermo.csv, profile.chunk).
    from_step : int, optional
        First LAMMPS timestep of the window; default provenance ``steady.from_step``.

    Returns
    -------
    BulkResult

    Raises
    ------
    ValueError
        If provenance.json is not a JSON object (read_provenance: the file named), if the
        run is not of a homogeneous-shear deck, if it did not reach steady state and no
        `from_step` is given, if the window holds fewer than 2 N_BLOCKS thermo rows, or
        if profile.chunk cannot be read.
    FileNotFoundError
        If provenance.json, thermo.csv or profile.chunk is missing.
    """
    path = Path(path)
    record = read_provenance(path / rundir.PROVENANCE)
    if not geometry_of(record.get("deck")).homogeneous:
        raise ValueError(f"{path} holds a {record.get('deck')} run, not a homogeneous shear (simple_shear)")
    if from_step is None:
        if not record["steady"]["reached"]:
            raise ValueError(f"{path}: the run did not reach steady state (status "
                             f"{record['status']}); pass from_step to average anyway")
        from_step = record["steady"]["from_step"]
    params = record["parameters"]
    rows = rundir.read_thermo(path / rundir.THERMO)
    values = bulk_values(rows, params, from_step)
    control = params.get("control", "pressure")
    target = params["p0"] if control == "pressure" else None
    reached = target is None or abs(values["pressure"] / target - 1) <= PRESSURE_TOL
    y, vx = velocity_profile(path / rundir.PROFILE, from_step)
    slope, intercept = np.polyfit(y, vx, 1)            # vx per unit fraction of ly
    ly = rows["ly"][rows["step"] >= from_step].mean()
    deviation = float(np.max(np.abs(vx - (slope * y + intercept))) / (values["shear_rate"] * ly))
    return BulkResult(**values, control=control, pressure_target=target, pressure_reached=reached,
                      shear_rate_requested=float(params["inertial_number"] * np.sqrt(params["phi"] * params["p0"])),
                      profile_shear_rate=float(slope / ly), profile_deviation=deviation,
                      homogeneous=deviation <= LINEARITY_TOL, n_blocks=N_BLOCKS,
                      steps=(int(from_step), int(rows["step"][-1])))


def steady_bulk(run_dir, record, rows, tol):
    """(window_verdict, BulkResult or None) of a finished simple-shear run: over its steady
    window, or, when the drift test is only 'noisy' (consistent with `tol` but not resolved
    to half of it), over everything after the start-up transient. A drifting run, or one
    with too few rows after the transient for the blocks ("transient"), has no bulk value.

    Parameters
    ----------
    run_dir : str or pathlib.Path
        The run directory.
    record : dict
        Its provenance (``deck``, ``parameters``, ``steady``).
    rows : dict of str to numpy.ndarray
        Its thermo columns (thermo.csv).
    tol : float
        The largest relative drift of a watched series over the window.

    Returns
    -------
    verdict : str
        "steady" (the runner's steady window, or a tail that passes the drift test),
        "noisy", "drifting" or "transient".
    result : BulkResult or None
        None for "drifting" and "transient".
    """
    if record["steady"]["reached"]:
        verdict, start = "steady", record["steady"]["from_step"]
    else:
        tail = monitor.judged_rows(record["deck"], rows, record["parameters"])
        if len(tail["step"]) < 2 * N_BLOCKS:
            return "transient", None
        verdict = monitor.window_verdict(monitor.watched_series(record["deck"], record["parameters"], tail), tol)
        start = int(tail["step"][0])
    if verdict == "drifting":
        return verdict, None
    return verdict, bulk_run(run_dir, from_step=start)


def pressure_warning(bulk):
    """One sentence when a pressure-controlled box did not hold its p0, else None.

    Parameters
    ----------
    bulk : dict
        BulkResult.to_dict(), or bulk.json as read (pressure and pressure_target in ρgd).

    Returns
    -------
    str or None
    """
    if bulk["pressure_reached"]:
        return None
    return (f"sigma_yy = {bulk['pressure']:.4g} +- {bulk['pressure_err']:.2g} rho g d over the "
            f"window, p0 = {bulk['pressure_target']:g} asked (more than {PRESSURE_TOL:.0%} off): "
            "the box never held its pressure (compact_steps too short, or gain too low); "
            "its mu and phi are not the material's at p0")
