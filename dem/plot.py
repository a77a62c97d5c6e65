"""Force-network figure (seed Fig. 1): one segment per contact between the grain centres,
line width ∝ |N|, red compressive (N > 0), green tensile (N < 0), blue ≈ 0 (|N| below
``zero_frac`` of max |N|). Contacts across the periodic boundary are drawn from both
sides (the segment and its periodic image), clipped to the cell. The colour code is a legend
below the cell (powderwaves.style), the state in the title in mathtext."""
from __future__ import annotations

import numpy as np


def force_network(pk, ax=None, width_max=3.0, zero_frac=0.05, show_grains=True):
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    from powderwaves.style import pyplot

    plt = pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(10, 10 * pk.lengths[1] / pk.lengths[0] + 0.5))
    L = np.asarray(pk.lengths)
    pos = np.asarray(pk.position) % L
    if show_grains:
        ax.add_collection(PatchCollection([Circle(p, r) for p, r in zip(pos, pk.radius)], facecolor="0.93",
                                          edgecolor="0.75", linewidth=0.2))
    if pk.n_contacts:
        N = np.asarray(pk.normal_force)
        a = pos[pk.ci]
        d = np.asarray(pk.normal) * (pk.radius[pk.ci] + pk.radius[pk.cj] - pk.overlap)[:, None]
        b = a + d
        bw = b % L  # the image of the contact segment that ends inside the cell
        segs = [np.stack([a, b], 1), np.stack([bw - d, bw], 1)]
        wrapped = np.any((b < 0) | (b >= L), axis=1)
        nmax = max(np.abs(N).max(), 1e-300)
        color = np.where(np.abs(N) < zero_frac * nmax, "blue", np.where(N > 0, "red", "green"))
        width = np.maximum(width_max * np.abs(N) / nmax, 0.3)
        all_segs = np.concatenate([segs[0], segs[1][wrapped]])
        all_c = np.concatenate([color, color[wrapped]])
        all_w = np.concatenate([width, width[wrapped]])
        ax.add_collection(LineCollection(all_segs, colors=all_c, linewidths=all_w))
    ax.set_xlim(0, L[0])
    ax.set_ylim(0, L[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.grid(False)
    for sp in ax.spines.values():
        sp.set_visible(True)
    ax.set_title(rf"$N = {pk.n}$, $P^* = {pk.pressure:.3g}$, $\Phi = {pk.phi:.3f}$, $z = {pk.z:.2f}$, "
                 rf"cell ${L[0]:.3g} \times {L[1]:.3g}\,d_{{\max}}$", fontsize=9)
    keys = [Line2D([], [], color="red", lw=2.0, label=r"compressive, $N > 0$"),
            Line2D([], [], color="green", lw=2.0, label=r"tensile, $N < 0$"),
            Line2D([], [], color="blue", lw=1.0, label=rf"$|N| < {zero_frac:g}\,\max|N|$"),
            Line2D([], [], color="0.3", lw=width_max, label=rf"width $\propto |N|$, $\max|N| = {nmax_or_0(pk):.3g}\,F_0$")]
    ax.legend(handles=keys, loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=4, frameon=False)
    return ax


def nmax_or_0(pk) -> float:
    """The largest |N| of the packing's contacts [F0] (0 without contacts)."""
    return float(np.abs(np.asarray(pk.normal_force)).max()) if pk.n_contacts else 0.0
