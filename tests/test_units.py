"""rheo_model.units owns the unit conventions: its conversions invert each other, the
decks compute the same γ̇ and stress unit in LAMMPS syntax, and no other module of the
package carries its own φu = 0.6 or ρp = 6/π."""
import ast
import math
import re
from pathlib import Path

import pytest

from dem_inputs import decks
from rheo_model import units

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rheo_model", "dem_inputs", "validation", "rheo_cli", "benchmarks")


def test_the_shear_rate_is_gdr_midis_inertial_number_in_si_units():
    # The reference is the dimensional definition I = γ̇ d/√(P/ρp) (GDR MiDi 2004), worked
    # in SI for glass beads (d = 1 mm, ρp = 2500 kg/m³, g = 9.81 m/s²) at the stress unit's
    # φu = 0.6 and at a flow's own φ = 0.55: P = 17.45 ρgd with ρ = φρp is 17.45 φ ρp g d Pa,
    # and γ̇ in s⁻¹ over √(g/d) is in the project's unit. Only round-off separates them.
    d, rho_p, g = 1e-3, 2500.0, 9.81
    for phi in (units.PHI_UNITS, 0.55):
        pressure_si = 17.45 * phi * rho_p * g * d
        gamma_dot_si = 0.1 * math.sqrt(pressure_si / rho_p) / d
        assert units.shear_rate(0.1, 17.45, phi) == pytest.approx(gamma_dot_si / math.sqrt(g / d), rel=1e-13)
        assert units.inertial_number(gamma_dot_si / math.sqrt(g / d), 17.45, phi) == pytest.approx(0.1, rel=1e-13)


def test_the_inertial_number_and_the_shear_rate_invert_each_other():
    assert units.inertial_number(units.shear_rate(0.03, 5.0, 0.58), 5.0, 0.58) == pytest.approx(0.03, rel=1e-15)
    assert units.inertial_number(-0.5, 10.0) == units.inertial_number(0.5, 10.0)   # |γ̇|


def test_a_lammps_stress_over_the_bulk_density_is_in_rho_g_d():
    # ρ = φu ρp = 0.6·6/π = 1.1459 m/d³: a LAMMPS stress of 1.1459 m g/d² is 1 ρgd
    assert units.from_lammps_stress(0.6 * 6 / math.pi) == pytest.approx(1.0, rel=1e-15)
    assert units.to_lammps_stress(units.from_lammps_stress(3.0, 0.55), 0.55) == pytest.approx(3.0, rel=1e-15)


def test_the_simple_shear_deck_converts_as_the_units_module():
    """The deck's `rate` and `plmp` formulas, evaluated with its own defaults, equal
    units.shear_rate and units.to_lammps_stress (a bare-lmp user gets the same γ̇)."""
    text = (decks.DECK_DIR / "in.simple_shear").read_text()
    p = {k: float(decks.defaults("simple_shear")[k]) for k in ("inertial_number", "p0", "phi")}
    formulas = dict(re.findall(r"^variable\s+(rate|plmp)\s+equal\s+(\S+)", text, re.M))
    assert set(formulas) == {"rate", "plmp"}, "the deck's rate/plmp variables were renamed"

    def evaluate(formula):
        expression = re.sub(r"\$\{(\w+)\}", lambda m: repr(p[m.group(1)]), formula)
        return eval(expression.replace("PI", "math.pi").replace("^", "**"), {"math": math, "sqrt": math.sqrt})

    assert evaluate(formulas["rate"]) == pytest.approx(units.shear_rate(p["inertial_number"], p["p0"], p["phi"]), rel=1e-14)
    assert evaluate(formulas["plmp"]) == pytest.approx(units.to_lammps_stress(p["p0"], p["phi"]), rel=1e-14)
    assert p["phi"] == units.PHI_UNITS


STYLE_KEYWORDS = {"lw", "linewidth", "alpha", "ms", "markersize", "mew", "markeredgewidth",
                  "elinewidth", "capsize", "fontsize", "width", "height", "pad", "shrink"}
"""Matplotlib keywords whose value is a drawing size or an opacity, not a volume fraction:
`lw=0.6` is a line 0.6 points wide, and is not the unit's φu."""


def _unit_literals(source):
    """(line, text) of every 0.6 literal and every 6/π product in the code `source`
    (docstrings and comments are text, and not searched; a 0.6 given to a matplotlib style
    keyword, STYLE_KEYWORDS, is a size, not φu)."""
    tree = ast.parse(source)
    styles = {id(k.value) for k in ast.walk(tree) if isinstance(k, ast.keyword) and k.arg in STYLE_KEYWORDS}
    found = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Constant) and node.value == 0.6 and not isinstance(node.value, bool)
                and id(node) not in styles):
            found.append((node.lineno, "0.6"))
        if (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div)
                and isinstance(node.left, ast.Constant) and node.left.value == 6
                and isinstance(node.right, ast.Attribute) and node.right.attr == "pi"):
            found.append((node.lineno, "6 / pi"))
    return found


def test_the_unit_literal_search_finds_a_volume_fraction_and_passes_a_line_width():
    """The search itself can fail: a bare 0.6 in arithmetic or a default, and 6/π, are found;
    a line width of 0.6 points and the grey "0.6" are not."""
    code = ("rho = 0.6 * rho_p\ndef f(phi=0.6): pass\nrho_p = 6 / math.pi\n"
            "ax.plot(x, y, lw=0.6, color='0.6')\nax.axvline(0.6, lw=1)\n")
    assert sorted(_unit_literals(code)) == [(1, "0.6"), (2, "0.6"), (3, "6 / pi"), (5, "0.6")]


def test_no_module_but_units_carries_the_unit_constants():
    offenders = {str(path.relative_to(ROOT)): hits
                 for package in PACKAGES for path in sorted((ROOT / package).rglob("*.py"))
                 if path.name != "units.py" and (hits := _unit_literals(path.read_text()))}
    assert offenders == {}, f"use rheo_model.units (PHI_UNITS, RHO_P) instead: {offenders}"
