"""How rough a frozen base is: grains per unit area and the scatter of the height at which
a probe sphere lowered onto it comes to rest.

A probe of diameter `probe` (d) lowered vertically at (x, y) touches base grain i (centre
z_i, radius r_i) at the height z_i + sqrt((r_i + r_p)^2 - s_i^2), s_i its horizontal
distance (periodic in x and y); it rests on the highest such contact. The standard
deviation of that height over random (x, y) is the roughness (d). Lengths in d, areas in
d^2. Values measured on the project's bases: docs/lab_notes.md.
"""
import numpy as np

PROBES = 4000      # random drops: the std of the rest height is then known to ~1 %


def probe_heights(centres, radii, box, probe=1.0, n=PROBES, seed=1):
    """Rest heights (d) of a probe sphere dropped at `n` random (x, y) on the base grains
    (centres (N, 3), radii (N,)) of a box [xlo, xhi, ylo, yhi], periodic in x and y.

    Parameters
    ----------
    centres : numpy.ndarray
        Base grain centres, shape (N, 3), d.
    radii : numpy.ndarray
        Their radii, shape (N,), d.
    box : sequence of float
        (xlo, xhi, ylo, yhi), d.
    probe : float, optional
        The probe's diameter, d.
    n : int, optional
        Number of drops.
    seed : int, optional
        Seed of the drops' positions (numpy.random.default_rng).

    Returns
    -------
    numpy.ndarray
        Shape (n,): the height (d) of the probe's centre at rest on the highest grain it
        touches, -inf where it touches none.
    """
    rng = np.random.default_rng(seed)
    lx, ly = box[1] - box[0], box[3] - box[2]
    drops = np.column_stack([box[0] + lx * rng.random(n), box[2] + ly * rng.random(n)])
    dx = drops[:, None, 0] - centres[None, :, 0]
    dy = drops[:, None, 1] - centres[None, :, 1]
    dx -= lx * np.round(dx / lx)
    dy -= ly * np.round(dy / ly)
    reach = (radii[None, :] + probe / 2) ** 2 - dx ** 2 - dy ** 2
    height = np.where(reach >= 0, centres[None, :, 2] + np.sqrt(np.maximum(reach, 0)), -np.inf)
    return height.max(axis=1)


def roughness(centres, radii, box, probe=1.0):
    """{'grains_per_area' (1/d^2), 'probe_height_std' (d), 'probe': probe diameter (d)}.

    Parameters
    ----------
    centres : array_like
        Base grain centres, shape (N, 3), d.
    radii : array_like
        Their radii, shape (N,), d.
    box : sequence of float
        (xlo, xhi, ylo, yhi), d.
    probe : float, optional
        The probe's diameter, d.

    Returns
    -------
    dict
        ``grains_per_area``: N over the box's area lx ly, 1/d^2; ``probe_height_std``: the
        std of PROBES rest heights (probe_heights, those that touched a grain), d;
        ``probe``: the probe's diameter, d.
    """
    heights = probe_heights(np.asarray(centres, float), np.asarray(radii, float), box, probe)
    area = (box[1] - box[0]) * (box[3] - box[2])
    return {"grains_per_area": float(len(radii) / area),
            "probe_height_std": float(np.std(heights[np.isfinite(heights)])), "probe": probe}
