"""Synthetic DEM outputs with known fields, for the tests and the benchmark.

They are written in the run directory contract of dem_inputs (a LAMMPS custom dump with
the columns of `validation.post.dumps.REQUIRED_COLUMNS` plus angular velocities, and a
provenance.json), so the post-processing reads them exactly as it reads real runs.
"""
import json
from pathlib import Path

import numpy as np

from validation.post.contacts import FORCE_COLUMNS, FORCES_NAME, PAIR_COLUMNS, PAIRS_NAME
from validation.post.dumps import DUMP_NAME, PROVENANCE_NAME

COLUMNS = ("id type radius x y z vx vy vz omegax omegay omegaz "
           "c_sa[1] c_sa[2] c_sa[3] c_sa[4] c_sa[5] c_sa[6]")


def simple_cubic(nx, ny, nz, spacing=1.0, z0=0.0):
    """(n, 3) centres of a simple cubic lattice whose lowest layer is at height z0."""
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    return np.column_stack([(i.ravel() + 0.5) * spacing, (j.ravel() + 0.5) * spacing,
                            z0 + k.ravel() * spacing])


def write_frame(f, step, box, positions, velocities, virial, radius=0.5, types=1):
    """Append one frame. box: (3, 2) lo/hi bounds; virial: (n, 6) c_sa values
    (LAMMPS sign: -stress * volume); radius, types: scalars or (n,) arrays."""
    n = len(positions)
    f.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\n"
            "ITEM: BOX BOUNDS pp pp fm\n")
    np.savetxt(f, box, fmt="%.10g")
    f.write(f"ITEM: ATOMS {COLUMNS}\n")
    table = np.column_stack([np.arange(1, n + 1), np.broadcast_to(types, n),
                             np.broadcast_to(radius, n), positions, velocities,
                             np.zeros((n, 3)), virial])
    np.savetxt(f, table, fmt=["%d", "%d"] + ["%.9g"] * 16)


def write_run(directory, frames, deck="chute", z_ref=0.0, status="finished",
              steady_from=0, reached=True, pairs=None, forces=None, parameters=None):
    """A run directory with dump.lammpstrj from `frames` (an iterable of write_frame
    keyword dicts), a provenance.json (deck variables `parameters`, if given) and the
    contact dumps: `pairs`, an iterable of (step, (n, 9) table in PAIR_COLUMNS order), and
    `forces`, of (step, (n_atoms, 3) total force per atom, rows in atom-id order);
    returns its path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / DUMP_NAME, "w") as f:
        for frame in frames:
            write_frame(f, **frame)
    if pairs is not None:
        write_local(directory / PAIRS_NAME, pairs, PAIR_COLUMNS, "ENTRIES")
    if forces is not None:
        by_id = ((step, np.column_stack([np.arange(1, len(f) + 1), f])) for step, f in forces)
        write_local(directory / FORCES_NAME, by_id, FORCE_COLUMNS, "ATOMS")
    key = "z_base" if deck == "chute" else "z_plate"
    provenance = {"deck": deck, "status": status, "dt": 1e-4,
                  "steady": {"reached": reached, "from_step": steady_from,
                             "criterion": "synthetic"},
                  "geometry": {key: z_ref}, "phi_for_stress_units": 0.6}
    if parameters is not None:
        provenance["parameters"] = dict(parameters)
    (directory / PROVENANCE_NAME).write_text(json.dumps(provenance))
    return directory


def write_local(path, frames, columns, item):
    """A LAMMPS dump of `columns` under "ITEM: <item>" (ENTRIES: a local dump, its first two
    columns integers; ATOMS: the first); frames: iterable of (step, (n, len(columns)))."""
    ints = 2 if item == "ENTRIES" else 1
    with open(path, "w") as f:
        for step, table in frames:
            f.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF {item}\n{len(table)}\n"
                    "ITEM: BOX BOUNDS pp pp fm\n0 1\n0 1\n0 1\n"
                    f"ITEM: {item} {' '.join(columns)}\n")
            np.savetxt(f, table, fmt=["%d"] * ints + ["%.9g"] * (len(columns) - ints))


def write_chunk(path, outputs):
    """A fix ave/chunk file; outputs: iterable of (step, z_centres, count, vx, density)."""
    with open(path, "w") as f:
        f.write("# Chunk-averaged data for fix prof and group flow\n"
                "# Timestep Number-of-chunks Total-count\n"
                "# Chunk Coord1 Ncount vx vy vz density/number\n")
        for step, z, count, vx, density in outputs:
            f.write(f"{step} {len(z)} {count.sum():g}\n")
            for k, row in enumerate(zip(z, count, vx, density), 1):
                f.write(f"  {k} {row[0]:.6g} {row[1]:.9g} {row[2]:.9g} 0 0 {row[3]:.9g}\n")


# Model-made "DEM" cases: a known model's steady states in the processed-case form, for
# testing the comparison, the report and the notebooks without DEM noise.
MODEL_BIN = 0.5
CONTACT = {"kn": 2e5, "kt_kn": 2 / 7, "gamman": 50, "gammat_gamman": 0.5, "mu": 0.5,
           "contact": "hooke", "damping": "mass_velocity", "poly": 0, "dt": 1e-4, "phi": 0.6}


def model_provenance(deck, status, geometry):
    return {"deck": deck, "status": status, "geometry": geometry, "parameters": dict(CONTACT),
            "steady": {"reached": status == "finished", "from_step": 0 if status == "finished" else None}}


def model_chute_profile(theta, h, rheology, rel_err=1e-3):
    """A chute profile dict made by ``rheology``: averaged over 0.5 d bins as DEM is, φ = 0.6
    inside the layer, grains above it at the surface speed, errors ``rel_err`` u_surface."""
    from rheo_model import InclinedPlane, solve
    from validation.post.chute_data import bin_average

    flow = solve(InclinedPlane(theta, h), rheology)
    z = np.arange(MODEL_BIN / 2, h + 3, MODEL_BIN)
    I = np.interp(z, flow.z, flow.inertial_number)
    sigma = np.clip(np.cos(np.radians(theta)) * (h - z), 1e-3, None)
    rate = np.interp(z, flow.z, flow.gamma_dot)
    return {"z": z.tolist(), "u": bin_average(flow.z, flow.u, flow.u_surface, h, z, MODEL_BIN).tolist(),
            "u_err": (rel_err * flow.u_surface * np.ones_like(z)).tolist(), "bin": MODEL_BIN,
            "phi": np.where(z < h, 0.6, 0.0).tolist(), "phi_err": [1e-3] * len(z), "I": I.tolist(), "I_err": (0.01 * I).tolist(),
            "mu": [float(np.tan(np.radians(theta)))] * len(z), "mu_err": [1e-3] * len(z),
            "normal_stress": sigma.tolist(), "normal_stress_err": (1e-3 * sigma).tolist(),
            "shear_stress": (np.tan(np.radians(theta)) * sigma).tolist(),
            "shear_stress_err": (1e-3 * sigma).tolist(),
            "gamma_dot": rate.tolist(), "gamma_dot_err": (0.01 * rate).tolist()}


def model_shear_case(p0, us, rheology, steps=range(0, 10000, 100)):
    """(profile, thermo) of plane shear under gravity driven at ``us`` made by ``rheology``:
    u on 0.5 d bins below the plate, and a plate friction series at the model's μ0."""
    from rheo_model.steady_flow import solve_plate_speed

    flow = solve_plate_speed(p0, us, rheology)
    z = np.arange(MODEL_BIN / 2, 16, MODEL_BIN)
    profile = {"z": z.tolist(), "u": np.interp(z, flow.z, flow.u).tolist(),
               "u_err": (1e-7 * us * np.ones_like(z)).tolist(), "bin": MODEL_BIN}
    thermo = {"step": list(steps), "plate_fx": [flow.parameters["mu0"]] * len(steps),
              "plate_fz": [-1.0] * len(steps)}
    return profile, thermo


def write_model_case(folder, name, provenance, profile, thermo):
    """A processed-case folder (provenance.json, profile.json, thermo.csv)."""
    import csv

    case = Path(folder) / name
    case.mkdir(parents=True)
    (case / "provenance.json").write_text(json.dumps(provenance))
    if profile is not None:
        (case / "profile.json").write_text(json.dumps(profile))
    with open(case / "thermo.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(list(thermo))
        writer.writerows(zip(*thermo.values()))


def on_standard_base(provenance):
    """The provenance with its deck's base the standard one (the campaign's scored base)."""
    return {**provenance, "parameters": {**provenance["parameters"], "base": "standard"}}


def write_model_made_runs(folder, rheology):
    """Six chute runs (24° at h = 4, 6, 10, 20; 22° at 12; 26° at 10), the arrest trials of
    `arrest_trials` about the model's hstop(24°) (so the DEM's hstop is resolved at 24°
    only), plane shear at P0 = 20 with u = 0.1 and 1, and eight
    homogeneous simple-shear points (bulk.json) of its μ(I), all made by ``rheology``; the
    chutes and plates on the standard base, the arrest trials' (arrest_probability counts
    only trials on it), so that they are one scored series; returns ``folder``."""
    from rheo_model.thresholds import stopping_height

    steps = list(range(0, 10000, 100))
    for theta, h in ((24.0, 4.0), (24.0, 6.0), (24.0, 10.0), (24.0, 20.0), (22.0, 12.0), (26.0, 10.0)):
        write_model_case(folder, f"chute_t{theta:g}_h{h:g}",
                         on_standard_base(model_provenance("chute", "finished", {"theta": theta, "h": h})),
                         model_chute_profile(theta, h, rheology), {"step": steps, "ke": [1.0] * len(steps)})
    for trial in arrest_trials(24.0, float(stopping_height(24.0, rheology).hstop[0]), np.random.default_rng(24)):
        write_model_case(folder, trial.name, trial.provenance, None, {"step": list(range(len(trial.thermo["time"]))),
                                                                      **trial.thermo})
    for us in (0.1, 1.0):
        profile, thermo = model_shear_case(20.0, us, rheology, steps)
        write_model_case(folder, f"shear_p20_u{us:g}",
                         on_standard_base(model_provenance("shear_gravity", "finished", {"p0": 20.0, "us": us})), profile,
                         thermo)
    for I in MODEL_SIMPLE_SHEAR_I:
        provenance = model_provenance("simple_shear", "finished", {"p0": 17.45, "inertial_number": I})
        provenance["parameters"].update(p0=17.45, inertial_number=float(I))
        write_model_case(folder, f"simple_I{I:.2g}", provenance, None, {"step": steps, "ke": [1.0] * len(steps)})
        bulk = {"I": I, "I_err": 0.01 * I, "mu": float(rheology.friction(I)), "mu_err": 0.003,
                "phi": 0.6, "phi_err": 0.001, "pressure": 17.45, "window_verdict": "steady",
                "steps": [steps[0], steps[-1]]}
        (Path(folder) / f"simple_I{I:.2g}" / "bulk.json").write_text(json.dumps(bulk))
    return Path(folder)


MODEL_SIMPLE_SHEAR_I = tuple(np.geomspace(1e-3, 0.4, 8))
"""Inertial numbers of the model-made homogeneous simple-shear points (as the campaign's
simple-shear cases span), with the DEM's error bars: mu to 0.003, I to 1 %."""


TRIAL_STEPS = (-0.6, -0.3, 0.0, 0.3, 0.6)
"""d: the arrest trials' thicknesses about hstop, and TRIAL_SEEDS their realizations: five
thicknesses x four seeds, the hstop ensembles' design (issue #29: >= 3 x >= 3)."""
TRIAL_SEEDS = (2, 3, 4, 5)
TRIAL_WIDTH = 0.15
"""d: the logistic width of the synthetic P(arrest | h) (the DEM's near 22-24 deg, where
one trial thickness of the bisection's 0.25 d went both ways)."""


def arrest_trial(theta, h, seed, arrested, box=10.0, t_end=500.0):
    """A processed arrest trial (DemCase) at θ (deg), h (d) on realization ``seed``: arrested
    at t = 100 (KE per grain falls to 0, the elastic arrest recorded), or flowing to
    ``t_end`` (√(d/g)) with a flat KE (neither steady nor slowing down: decided flowing)."""
    from validation.campaigns.dem_case import DemCase

    provenance = model_provenance("chute", "arrested" if arrested else "finished", {"theta": theta, "h": h})
    provenance["parameters"].update(u_init=1.0, base="standard", seed=seed, lx=box, ly=box)
    provenance["steady"] = {"reached": False, "from_step": None}
    provenance["campaign"] = {"trial": {"theta": theta, "h": h, "box": box, "seed": seed}}
    time = np.arange(0.0, t_end + 1.0)
    if arrested:
        provenance["arrest_times"] = {"elastic": 100.0}
    ke = np.where(time < 100.0, 1.0, 0.0) if arrested else np.ones_like(time)
    name = f"hstop_t{theta:g}_h{h:g}_s{seed}" + ("" if box == 10.0 else f"_L{box:g}")
    return DemCase(name, provenance, thermo={"time": time.tolist(), "ke": ke.tolist()})


def arrest_trials(theta, hstop, rng, width=TRIAL_WIDTH, steps=TRIAL_STEPS, seeds=TRIAL_SEEDS, box=10.0):
    """Arrest trials at θ (deg) about ``hstop`` (d), each outcome drawn from the logistic
    P(arrest | h) = 1/(1 + exp((h − hstop)/width)) with ``rng`` (numpy Generator): a trial
    per (hstop + step, seed), thicknesses rounded to 0.01 d."""
    return [arrest_trial(theta, round(hstop + step, 2), seed,
                         bool(rng.random() < 1 / (1 + np.exp(step / width))), box)
            for step in steps for seed in seeds]
