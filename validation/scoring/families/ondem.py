"""The ON-DEM inclined-plane benchmark (dem_inputs/ondem/, from weinhart/GranularChuteFlows):
what each case did against what the benchmark's README and Weinhart et al. 2012 lead one
to expect.

A case flows or arrests. Arrest is judged by both criteria
(validation.campaigns.jobs.arrest_times): the project's KE per grain < 1e-5 m g d and
MercuryDPM's E_kin/E_elastic < 1e-5, each after t = 10 √(d/g); the run stops at the one it
was watched by (`arrest` in its case). A family of the report with no metric: its cases
are of the benchmark's own material and base, outside the scored series, and the laws are
not run on them. Units: h in d, θ in degrees, times in √(d/g)."""
from dataclasses import asdict, dataclass

from validation.scoring.families.base import Family

README_SAYS = {14: "flows", 16: "flows", 18: "arrests", 20: "arrests"}
"""At 21 deg, as the benchmark's README writes it: "the flows of height 20 and 18 should
arrest, whereas the flows at height 16 and 14 should flow (though there might be some
variation)"."""
WEINHART_HSTOP_21 = 14.0
"""d: the stopping height at 21 deg on this base from a second-hand recollection of Weinhart
et al. 2012's fit (Granular Matter 14:531; theta1 ~ 17.5 deg, theta2 ~ 32 deg, A ~ 3.8),
UNVERIFIED: no one here has checked it against the paper; the report labels it so."""
T_BENCHMARK = 2500.0
"""sqrt(d/g): the benchmark's own horizon; a case that ends before it flowing is cut short,
not shown to flow."""
THICKNESS_PER_H = 0.87
"""h / H: H counts grains per unit area (H = N_flow d³/(Lx Ly)), so h = (π/6) H / φ at
φ = φu (rheo_model.units)."""


@dataclass(frozen=True)
class OndemOutcome:
    """One benchmark case: ``H`` (grains per area, d), ``h`` ≈ 0.87 H (d), ``theta`` (deg),
    ``outcome`` ('arrested' | 'flowing' | 'flowing, cut short' (finished before
    ``t_benchmark``) | 'running'), ``t_end`` (√(d/g)), ``ke_end`` (KE per grain at the end,
    m g d), ``arrest_times`` ({criterion: t or None}), what the README says and what the
    unverified Weinhart hstop implies.

    Attributes
    ----------
    case : str
        The case's name, ondem_H{H}_t{θ}.
    arrest_times : dict
        {"ke" | "elastic": first time the test held, √(d/g), or None}.
    readme_says : str or None
        README_SAYS at 21 deg ("flows" | "arrests"), None at other angles or H.
    weinhart_implies : str
        "flows" | "arrests" from h against WEINHART_HSTOP_21 at 21 deg, "-" elsewhere.
    t_benchmark : float
        √(d/g), T_BENCHMARK.
    """

    case: str
    H: int
    h: float
    theta: float
    outcome: str
    t_end: float
    ke_end: float
    arrest_times: dict
    readme_says: str | None
    weinhart_implies: str
    t_benchmark: float = T_BENCHMARK

    def to_dict(self):
        """The fields by name, for comparison.json.

        Returns
        -------
        dict
        """
        return asdict(self)


def is_ondem(case):
    """Whether a DEM case is one of the benchmark's (named ondem_H…)."""
    return case.name.startswith("ondem_H")


def ondem_outcomes(cases):
    """OndemOutcome of every ON-DEM case (named ondem_H…) among ``cases``.

    Parameters
    ----------
    cases : list of DemCase
        With their thermo series (time in √(d/g), ke per grain in m g d).

    Returns
    -------
    list of OndemOutcome
    """
    rows = []
    for case in cases:
        if not is_ondem(case):
            continue
        H = int(case.name.split("_")[1][1:])
        thermo = case.thermo
        t_end = float(thermo["time"][-1])
        outcome = {"arrested": "arrested", "finished": "flowing"}.get(case.status, "running")
        if outcome == "flowing" and t_end < T_BENCHMARK:
            outcome = "flowing, cut short"
        h = THICKNESS_PER_H * H
        theta = case.theta
        rows.append(OndemOutcome(
            case.name, H, h, theta, outcome, t_end, float(thermo["ke"][-1]),
            case.provenance.get("arrest_times") or {}, README_SAYS.get(H) if theta == 21 else None,
            ("flows" if h > WEINHART_HSTOP_21 else "arrests") if theta == 21 else "-"))
    return rows


def outcome_lines(rows):
    """The lines of a Markdown table of the OndemOutcome `rows` (h to 0.1 d, times in
    √(d/g)); none without rows."""
    if not rows:
        return []
    lines = ["| case | h (d) | outcome | t_end | KE/grain at end | arrest t (KE / E_kin/E_el) | README says | "
             "unverified: Weinhart hstop(21°) ≈ 14 d implies |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        times = " / ".join("-" if r.arrest_times.get(k) is None else f"{r.arrest_times[k]:.0f}"
                           for k in ("ke", "elastic"))
        lines.append(f"| {r.case} | {r.h:.1f} | {r.outcome} | {r.t_end:.0f} | {r.ke_end:.2g} | {times} | "
                     f"{r.readme_says or '-'} | {r.weinhart_implies} |")
    return lines


def cut_short_line(rows):
    """The report's line naming the cases that ended flowing before the benchmark's horizon
    (OndemOutcome rows); none without one."""
    short = [f"{r.case} (flowing at t = {r.t_end:.0f}, the benchmark runs to {r.t_benchmark:.0f})"
             for r in rows if r.outcome == "flowing, cut short"]
    return [f"Cut short: {', '.join(short)}.", ""] if short else []


class Ondem(Family):
    """The ON-DEM benchmark at 21 deg: what each case did (report lines, no metric)."""

    name = "ondem"
    title = "ON-DEM benchmark (21 deg)"

    def cases(self, dataset):
        return [case for case in dataset.every if is_ondem(case)]

    def score(self, cases, rheologies, scoring):
        return [], [row.to_dict() for row in ondem_outcomes(cases)]

    def section(self, data, figures):
        if not data:
            return []
        rows = [OndemOutcome(**r) for r in data]
        return (["## ON-DEM benchmark (21 deg)", "", "What each case did, against the benchmark README's "
                 "statement and an UNVERIFIED recollection of Weinhart et al. 2012's stopping height "
                 "(validation/scoring/families/ondem.py; not checked against the paper); t in sqrt(d/g).", ""]
                + cut_short_line(rows) + outcome_lines(rows) + [""])
