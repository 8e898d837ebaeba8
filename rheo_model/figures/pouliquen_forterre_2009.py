"""The paper's figures 4-8 redrawn from the model, each beside the local μ(I) prediction
where the paper draws that contrast, and in figs 5b, 6, 7b and 8 beside the non-local
granular fluidity (NGF, glass-bead parameters: the other non-local law). Every figure is computed as
data (JSON, units in the keys' docs below) and drawn from that data.

Units: lengths in d, velocities in √(gd), stresses in ρgd.
"""
import json
import time
from pathlib import Path

import numpy as np

from rheo_model import InclinedPlane, LocalMuI, PlaneShearGravity, solve
from rheo_model.ngf import NGF
from rheo_model.results import to_jsonable
from rheo_model.thresholds import critical_friction, stopping_height

FIG6_ANGLES = [21.0, 22.0, 23.0, 24.0, 26.0, 28.0]
FIG7_THICKNESSES = [38.0, 30.0, 20.0, 14.0, 10.0, 7.0, 5.0, 4.0]
FIG8_PRESSURES = [5.0, 10.0, 20.0, 50.0]
FLOW_RULE_BETA = 0.136  # Pouliquen (1999), glass beads: Fr = β h/hstop


def companions(rheology):
    """The laws drawn beside the self-activated model: 'local', the local μ(I) law sharing
    its μs, μ2, I0 and φ, and 'ngf', the NGF with its glass-bead defaults and the same φ.

    Parameters
    ----------
    rheology : SelfActivated
        The self-activated model (any law with ``mu_s``, ``mu2``, ``i0`` and ``phi``).

    Returns
    -------
    dict
        ``{"local": LocalMuI, "ngf": NGF}``.
    """
    return {"local": LocalMuI(mu_s=rheology.mu_s, mu2=rheology.mu2, i0=rheology.i0, phi=rheology.phi),
            "ngf": NGF(phi=rheology.phi)}


def figure4_data(rheology, others, resolution):
    """μ(I) of eq. 3.9, of the local law and of NGF's homogeneous law for I in [1e-4, 3].

    Parameters
    ----------
    rheology : SelfActivated
        The self-activated model.
    others : dict
        The companion laws by key, as :func:`companions` returns them.
    resolution : float
        Unused: μ(I) needs no grid.

    Returns
    -------
    dict
        ``I`` (60 values, log-spaced), ``mu_nonlocal``, ``mu_local``, ``mu_ngf`` (NGF's
        glass-bead μ(I)), ``mu_s``, ``mu_s_ngf``, ``mu2``, all dimensionless.
    """
    I = np.logspace(-4, np.log10(3.0), 60)
    local = others["local"]
    return {"I": I, "mu_nonlocal": rheology.friction(I), "mu_local": local.friction(I),
            "mu_ngf": others["ngf"].friction(I), "mu_s": rheology.mu_s, "mu_s_ngf": others["ngf"].mu_s,
            "mu2": rheology.mu2}


def figure5_data(rheology, others, resolution):
    """hstop(θ) (d), raw and minus one layer, of the self-activated model and of NGF
    (`hstop_ngf`, inf below its μs); the local law's single critical angle (deg).

    Parameters
    ----------
    rheology : SelfActivated
        The self-activated model.
    others : dict
        The companion laws by key, as :func:`companions` returns them.
    resolution : float
        Grid points per d.

    Returns
    -------
    dict
        ``theta`` (deg: 30 angles from atan μs + 0.3° to atan μ2 − 0.3°), ``hstop``,
        ``hstop_minus_layer``, ``hstop_ngf``, ``hstop_ngf_minus_layer`` (d),
        ``theta_local`` (deg).
    """
    theta = np.round(np.linspace(np.degrees(np.arctan(rheology.mu_s)) + 0.3,
                                 np.degrees(np.arctan(rheology.mu2)) - 0.3, 30), 3)
    stop = stopping_height(theta, rheology, resolution)
    ngf = stopping_height(theta, others["ngf"], resolution)
    return {"theta": theta, "hstop": stop.hstop, "hstop_minus_layer": stop.hstop_minus_layer,
            "hstop_ngf": ngf.hstop, "hstop_ngf_minus_layer": ngf.hstop_minus_layer,
            "theta_local": float(np.degrees(np.arctan(others["local"].mu_s)))}


def figure6_data(rheology, others, resolution):
    """Depth-averaged velocity ū (√(gd)) vs h (d) per angle, and Fr vs h/hstop: the
    self-activated model, the local law (same h), and NGF (its own h from its hstop).

    Parameters
    ----------
    rheology : SelfActivated
        The self-activated model.
    others : dict
        The companion laws by key, as :func:`companions` returns them.
    resolution : float
        Grid points per d.

    Returns
    -------
    dict
        ``curves``: per angle of FIG6_ANGLES, ``theta`` (deg), ``hstop``, ``h``,
        ``hstop_ngf``, ``h_ngf`` (d; ``h_ngf`` empty when NGF's hstop is inf),
        ``u_mean``, ``u_mean_local``, ``u_mean_ngf`` (√(gd)), ``froude``, ``froude_ngf``;
        ``flow_rule_beta``, β of Fr = β h/hstop.
    """
    curves = []
    hstop = stopping_height(FIG6_ANGLES, rheology, resolution).hstop
    hstop_ngf = stopping_height(FIG6_ANGLES, others["ngf"], resolution).hstop
    for theta, h_c, h_n in zip(FIG6_ANGLES, hstop, hstop_ngf):
        h = np.linspace(1.02 * h_c, max(40.0, 4 * h_c), 25)
        h_ngf = np.linspace(1.02 * h_n, max(40.0, 4 * h_n), 25) if np.isfinite(h_n) else np.array([])
        flows = [solve(InclinedPlane(theta, x), rheology, resolution) for x in h]
        locals_ = [solve(InclinedPlane(theta, x), others["local"], resolution) for x in h]
        ngf = [solve(InclinedPlane(theta, x), others["ngf"], resolution) for x in h_ngf]
        curves.append({"theta": theta, "hstop": h_c, "h": h,
                       "u_mean": [f.u_mean for f in flows], "froude": [f.froude for f in flows],
                       "u_mean_local": [f.u_mean for f in locals_], "hstop_ngf": h_n, "h_ngf": h_ngf,
                       "u_mean_ngf": [f.u_mean for f in ngf], "froude_ngf": [f.froude for f in ngf]})
    return {"curves": curves, "flow_rule_beta": FLOW_RULE_BETA}


def figure7_data(rheology, others, resolution, theta=24.0):
    """Normalised profiles u/u_surface vs z/h at 24° for h from 38 d down to 4 d, of the
    self-activated model and of NGF (`profiles_ngf`).

    Parameters
    ----------
    rheology : SelfActivated
        The self-activated model.
    others : dict
        The companion laws by key, as :func:`companions` returns them.
    resolution : float
        Grid points per d.
    theta : float, optional
        The inclination, in degrees.

    Returns
    -------
    dict
        ``theta`` (deg); ``profiles`` and ``profiles_ngf``, one per flowing h of
        FIG7_THICKNESSES: ``h`` (d), ``z_over_h``, ``u_over_surface``, ``shape_ratio``;
        ``bagnold_z``, ``bagnold_u``: z/h and u/u_surface of the Bagnold profile.
    """
    def profiles(law):
        found = []
        for h in FIG7_THICKNESSES:
            flow = solve(InclinedPlane(theta, h), law, resolution)
            if flow.flowing:
                found.append({"h": h, "z_over_h": flow.z / h, "u_over_surface": flow.u / flow.u_surface,
                              "shape_ratio": flow.shape_ratio})
        return found
    zeta = np.linspace(0, 1, 101)
    return {"theta": theta, "profiles": profiles(rheology), "profiles_ngf": profiles(others["ngf"]),
            "bagnold_z": zeta, "bagnold_u": 1 - (1 - zeta) ** 1.5}


def figure8_data(rheology, others, resolution, p0_profile=20.0):
    """Plane shear under gravity: profiles at P0 = 20, threshold μ0c(P0), u_plate(μ0) and
    band width δ (d) vs u_plate (√(gd)) per P0: the self-activated model, the local law
    and NGF (`*_ngf`).

    Parameters
    ----------
    rheology : SelfActivated
        The self-activated model.
    others : dict
        The companion laws by key, as :func:`companions` returns them.
    resolution : float
        Grid points per d.
    p0_profile : float, optional
        The P0 of the profiles, in ρgd.

    Returns
    -------
    dict
        ``p0_profile`` (ρgd); ``profiles``: ``mu0``, ``z`` (d), ``u_over_plate``; ``p0``
        (ρgd) with ``mu0_c``, ``mu0_c_ngf``; ``mu_s``; ``sweeps`` per P0 of FIG8_PRESSURES:
        ``p0``, ``mu0_c``, ``mu0*``, ``u_plate*`` (√(gd)), ``band_width*`` (d).
    """
    local, ngf = others["local"], others["ngf"]
    p0_grid = np.logspace(np.log10(2.5), 2, 14)
    thresholds = [critical_friction(p, rheology, resolution) for p in p0_grid]
    thresholds_ngf = [critical_friction(p, ngf, resolution) for p in p0_grid]
    mu_c = critical_friction(p0_profile, rheology, resolution)
    profiles = []
    for mu0 in np.linspace(mu_c + 0.01, rheology.mu2 - 0.03, 4):
        flow = solve(PlaneShearGravity(p0_profile, mu0), rheology, resolution)
        profiles.append({"mu0": mu0, "z": flow.z, "u_over_plate": flow.u / flow.u_plate})
    sweeps = []
    for p0 in FIG8_PRESSURES:
        start = critical_friction(p0, rheology, resolution)
        mu0, mu0_local = (s + (rheology.mu2 - 0.01 - s) * np.linspace(0, 1, 18)[1:] ** 2
                          for s in (start, local.mu_s))
        start_ngf = critical_friction(p0, ngf, resolution)
        mu0_ngf = start_ngf + (rheology.mu2 - 0.01 - start_ngf) * np.linspace(0, 1, 18)[1:] ** 2
        flows = [solve(PlaneShearGravity(p0, m), rheology, resolution) for m in mu0]
        locals_ = [solve(PlaneShearGravity(p0, m), local, resolution) for m in mu0_local]
        ngfs = [solve(PlaneShearGravity(p0, m), ngf, resolution) for m in mu0_ngf]
        sweeps.append({"p0": p0, "mu0_c": start, "mu0": mu0, "mu0_local": mu0_local,
                       "u_plate": [f.u_plate for f in flows], "band_width": [f.band_width for f in flows],
                       "u_plate_local": [f.u_plate for f in locals_],
                       "band_width_local": [f.band_width for f in locals_], "mu0_ngf": mu0_ngf,
                       "u_plate_ngf": [f.u_plate for f in ngfs], "band_width_ngf": [f.band_width for f in ngfs]})
    return {"p0_profile": p0_profile, "profiles": profiles, "p0": p0_grid, "mu0_c": thresholds,
            "mu0_c_ngf": thresholds_ngf, "mu_s": rheology.mu_s, "sweeps": sweeps}


def plot_figure4(data, ax):
    """Fig. 4: μ(I) of eq. 3.9, of the local law and of NGF, I on a log axis; the μs lines named.

    Parameters
    ----------
    data : dict
        The figure's data, as loaded back from JSON.
    ax : sequence of matplotlib.axes.Axes
        The one panel.
    """
    (ax,) = ax
    ax.semilogx(data["I"], data["mu_nonlocal"], label="non-local, eq. 3.9")
    ax.semilogx(data["I"], data["mu_local"], "--", label="local μ(I), same μs, μ2, I0")
    ax.semilogx(data["I"], data["mu_ngf"], "-.", color="C2", label="NGF (glass beads), homogeneous μ(I)")
    ax.axhline(data["mu_s"], color="0.6", lw=0.8, label=f"μs = {data['mu_s']:.3f} (non-local, local)")
    ax.axhline(data["mu_s_ngf"], color="C2", lw=0.6, ls=":", label=f"μs = {data['mu_s_ngf']:.3f} (NGF)")
    ax.set(xlabel="I", ylabel="μ = τ/P", title="Fig. 4: friction law in plane shear")
    ax.legend()


def plot_figure5(data, ax):
    """Fig. 5b: hstop(θ) of the self-activated model and NGF, and the local law's angle.

    Parameters
    ----------
    data : dict
        The figure's data, as loaded back from JSON.
    ax : sequence of matplotlib.axes.Axes
        The one panel.
    """
    (ax,) = ax
    ax.plot(data["theta"], data["hstop_minus_layer"], "o-", ms=3, label="non-local: hstop − 1 layer")
    ax.plot(data["theta"], data["hstop"], ":", color="C0", label="non-local: raw critical thickness")
    ax.plot(data["theta"], np.asarray(data["hstop_ngf_minus_layer"], float), "-.", color="C2",
            label="NGF (glass beads): hstop − 1 layer")
    ax.axvline(data["theta_local"], color="C1", ls="--", label="local μ(I): single angle atan μs")
    ax.set(xlabel="θ (deg)", ylabel="hstop / d", title="Fig. 5b: stopping height", ylim=(0, 15))
    ax.legend()


def plot_figure6(data, axes):
    """Fig. 6: ū against h, and the flow rule Fr against h/hstop, per angle.

    Parameters
    ----------
    data : dict
        The figure's data, as loaded back from JSON.
    axes : sequence of matplotlib.axes.Axes
        The two panels: ū against h, Fr against h/hstop.
    """
    ax_u, ax_fr = axes
    for i, curve in enumerate(data["curves"]):
        color = f"C{i}"
        ax_u.plot(curve["h"], curve["u_mean"], color=color, label=f"{curve['theta']:g}°")
        ax_u.plot(curve["h"], curve["u_mean_local"], "--", color=color, lw=0.8)
        ax_u.plot(curve["h_ngf"], curve["u_mean_ngf"], "-.", color=color, lw=0.8)
        ax_fr.plot(np.asarray(curve["h"]) / curve["hstop"], curve["froude"], color=color,
                   label=f"{curve['theta']:g}°")
        if curve["h_ngf"]:
            ax_fr.plot(np.asarray(curve["h_ngf"]) / curve["hstop_ngf"], curve["froude_ngf"], "-.",
                       color=color, lw=0.8)
    x = np.linspace(0, 20, 2)
    ax_fr.plot(x, data["flow_rule_beta"] * x, "k:", label="Fr = 0.136 h/hstop (glass beads)")
    h_max = max(max(curve["h"]) for curve in data["curves"])
    h_ngf = max((max(curve["h_ngf"]) for curve in data["curves"] if curve["h_ngf"]), default=0.0)
    ax_u.set(xlabel="h / d" + (f" (axis cut at h = {h_max:g}, the non-local range; NGF runs to "
                                f"{h_ngf:.0f})" if h_ngf > h_max else ""),
             ylabel="ū / √(gd)", title="Fig. 6a: depth-averaged velocity", xlim=(0, h_max))
    shown = [u for c in data["curves"] for h, u in [*zip(c["h"], c["u_mean"]), *zip(c["h"], c["u_mean_local"]),
                                                    *zip(c["h_ngf"], c["u_mean_ngf"])] if h <= h_max]
    ax_u.set_ylim(0, 1.05 * max(shown))
    ax_fr.set(xlabel="h / hstop (each law's own hstop)", ylabel="Fr = ū/√(gh cosθ)",
              title="Fig. 6b: flow rule", xlim=(0, 20))
    styles = {ax_u: _style_handles({"non-local": "-", "local μ(I)": "--", "NGF": "-."}),
              # the local law has no finite hstop (0 above μs): no curve against h/hstop
              ax_fr: _style_handles({"non-local": "-", "NGF": "-.", "local μ(I): no hstop, not drawn": "none"})}
    for ax in (ax_u, ax_fr):
        handles, _ = ax.get_legend_handles_labels()
        ax.legend(handles=handles + styles[ax], fontsize=7, handlelength=3, title="colour: θ", title_fontsize=7)


def plot_figure7(data, ax):
    """Fig. 7b: u/u_surface against z/h per thickness, beside NGF and Bagnold's profile.

    Parameters
    ----------
    data : dict
        The figure's data, as loaded back from JSON.
    ax : sequence of matplotlib.axes.Axes
        The one panel.
    """
    (ax,) = ax
    for i, profile in enumerate(data["profiles"]):
        ax.plot(profile["u_over_surface"], profile["z_over_h"], color=f"C{i}", label=f"h = {profile['h']:g} d")
        ngf = [p for p in data["profiles_ngf"] if p["h"] == profile["h"]]
        if ngf:
            ax.plot(ngf[0]["u_over_surface"], ngf[0]["z_over_h"], "-.", color=f"C{i}", lw=0.8)
    ax.plot(data["bagnold_u"], data["bagnold_z"], "k--", lw=2, label="Bagnold (local)")
    ax.set(xlabel="u / u_surface", ylabel="z / h", title=f"Fig. 7b: profiles at {data['theta']:g}°")
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + _style_handles({"non-local": "-", "NGF": "-."}), fontsize=7, handlelength=3)


def plot_figure8(data, axes):
    """Fig. 8: plane shear under gravity, profiles, yield threshold, plate speed, band width.

    Parameters
    ----------
    data : dict
        The figure's data, as loaded back from JSON.
    axes : sequence of matplotlib.axes.Axes
        The five panels: u/u_plate against z, the same on a log axis, μ0c(P0),
        u_plate(μ0), δ(u_plate).
    """
    ax_u, ax_log, ax_c, ax_plate, ax_band = axes
    for profile in data["profiles"]:
        label = f"τ0/P0 = {profile['mu0']:.3f}"
        ax_u.plot(profile["u_over_plate"], profile["z"], label=label)
        ax_log.semilogx(profile["u_over_plate"], profile["z"], label=label)
    for ax in (ax_u, ax_log):
        ax.invert_yaxis()
        ax.set(ylabel="depth below plate z / d")
    ax_u.set(xlabel="u / u_plate", title=f"Fig. 8a: non-local law (eq. 3.9), P0 = {data['p0_profile']:g} ρgd",
             ylim=(15, 0))
    ax_log.set(xlabel="u / u_plate (log)", title="creeping tail, non-local law (eq. 3.9)", xlim=(1e-8, 1.5))
    ax_u.legend(fontsize=7, title="non-local only: the local law and NGF in 8b-d", title_fontsize=6)
    ax_c.semilogx(data["p0"], data["mu0_c"], "o-", ms=3, label="non-local")
    ax_c.semilogx(data["p0"], data["mu0_c_ngf"], "-.", color="C2", label="NGF")
    ax_c.axhline(data["mu_s"], color="C1", ls="--", label="local: μs")
    ax_c.set(xlabel="P0 / ρgd", ylabel="threshold τ0/P0", title="Fig. 8b: yield vs pressure")
    ax_c.legend(fontsize=7)
    for i, sweep in enumerate(data["sweeps"]):
        color = f"C{i}"
        ax_plate.plot(sweep["mu0"], sweep["u_plate"], color=color, label=f"P0 = {sweep['p0']:g} ρgd")
        ax_plate.plot(sweep["mu0_local"], sweep["u_plate_local"], "--", color=color, lw=0.8)
        ax_band.semilogx(sweep["u_plate"], sweep["band_width"], "o-", ms=3, color=color,
                         label=f"P0 = {sweep['p0']:g} ρgd")
        ax_band.semilogx(sweep["u_plate_local"], sweep["band_width_local"], "--", color=color, lw=0.8)
        ax_plate.plot(sweep["mu0_ngf"], sweep["u_plate_ngf"], "-.", color=color, lw=0.8)
        ax_band.semilogx(sweep["u_plate_ngf"], sweep["band_width_ngf"], "-.", color=color, lw=0.8)
    ax_plate.set(xlabel="τ0/P0", ylabel="u_plate / √(gd)", title="Fig. 8c: plate speed")
    ax_band.set(xlabel="u_plate / √(gd)", ylabel="δ / d (u = 0.1 u_plate)", title="Fig. 8d: band width")
    styles = _style_handles({"non-local": "-", "local μ(I)": "--", "NGF": "-."})
    for ax in (ax_plate, ax_band):
        handles, _ = ax.get_legend_handles_labels()
        ax.legend(handles=handles + styles, fontsize=7, handlelength=3, title="colour: P0 / ρgd",
                  title_fontsize=7)


FIGURES = {
    "figure4": (figure4_data, plot_figure4, 1),
    "figure5b": (figure5_data, plot_figure5, 1),
    "figure6": (figure6_data, plot_figure6, 2),
    "figure7b": (figure7_data, plot_figure7, 1),
    "figure8": (figure8_data, plot_figure8, 5),
}


def _style_handles(styles):
    """Legend proxies: a black line per {label: line style}."""
    from matplotlib.lines import Line2D
    return [Line2D([], [], color="k", ls=ls, label=label) for label, ls in styles.items()]


COLUMNS = 3
"""Most panels in a row: a figure of more panels wraps onto a grid (fig. 8: 2 x 3)."""


def draw(name, data, path):
    """Draw figure ``name`` from its data (as loaded back from JSON) into ``path`` (PNG),
    its panels on a grid of at most COLUMNS per row (unused cells hidden).

    Parameters
    ----------
    name : str
        A key of FIGURES.
    data : dict
        The figure's data, as loaded back from JSON.
    path : str or pathlib.Path
        The PNG to write.

    Raises
    ------
    KeyError
        If ``name`` is not in FIGURES.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot, panels = FIGURES[name][1:]
    rows, columns = -(-panels // COLUMNS), min(panels, COLUMNS)
    fig, axes = plt.subplots(rows, columns, figsize=(5.2 * columns, 4.4 * rows), squeeze=False)
    cells = list(axes.flat)
    for spare in cells[panels:]:
        spare.set_visible(False)
    plot(data, cells[:panels])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_files(names=None):
    """The files `make_all` writes for `names` (keys of FIGURES; None or empty for all):
    each figure's JSON and PNG, paths inside its folder."""
    return [f"{name}.{ext}" for name in (names or FIGURES) for ext in ("json", "png")]


def make_all(out, rheology, resolution, names=None, progress=None):
    """Compute each figure's data, write ``out/<name>.json``, draw ``out/<name>.png``
    from the JSON; returns the written paths. ``progress``: a text stream (e.g. stderr)
    that gets one line per figure as it starts, with the time so far.

    Parameters
    ----------
    out : str or pathlib.Path
        The directory, created if missing.
    rheology : SelfActivated
        The self-activated model.
    resolution : float
        Grid points per d.
    names : sequence of str, optional
        Keys of FIGURES; None or empty for all.
    progress : file-like, optional
        The text stream for progress lines, or None for none.

    Returns
    -------
    list of pathlib.Path
        The JSON and PNG of each figure, in turn.

    Raises
    ------
    KeyError
        If a name is not in FIGURES.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    others = companions(rheology)
    written, start = [], time.monotonic()
    names = list(names or FIGURES)
    for k, name in enumerate(names, 1):
        if progress is not None:
            # one write, its newline in it: a signal between print's text and end would glue
            # the error line that reports it to this one
            progress.write(f"figures: [{k}/{len(names)}] {name} ({time.monotonic() - start:.0f} s so far)\n")
            progress.flush()
        compute = FIGURES[name][0]
        data = to_jsonable(compute(rheology, others, resolution))
        data["parameters"] = {**rheology.parameters(), "resolution": resolution}
        json_path = out / f"{name}.json"
        json_path.write_text(json.dumps(data))
        draw(name, json.loads(json_path.read_text()), out / f"{name}.png")
        written += [json_path, out / f"{name}.png"]
    return written
