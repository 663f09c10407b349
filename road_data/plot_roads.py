"""Plot the project's road profiles into road_data/roads.png.

Run from anywhere (no arguments)::

    python -m road_data.plot_roads      # or: python road_data/plot_roads.py

Panels: (a) ISO 8608 displacement PSDs of classes A-H with the Welch estimate
of a synthesised class C profile; (b) the two stand-ins for the paper's Carsim
roads; (c) the measured Belgian-block road along its reference line.

Importing the module changes nothing: the figure is a :class:`matplotlib.figure.Figure`
drawn on its own canvas, so no pyplot backend is chosen, and :func:`main` writes it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from scipy.signal import welch

from cosim.roads import iso8608
from cosim.roads.crg import read_crg_profile
from cosim.roads.paper import bumpy_random_road, rough_straight_lane

HERE = Path(__file__).resolve().parent
OUTPUT = HERE / "roads.png"
BELGIAN_BLOCK = HERE / "belgian_block.crg"
PAPER_SPEED = 12.5  # m/s, for the time axis of panel (b)
PSD_DEMO_LENGTH = 1000.0  # m
PSD_DEMO_SPACING = 0.05  # m
PSD_DEMO_SEED = 2024
PSD_NPERSEG = 4096
METRES_TO_CM = 100.0


def main(output: str | Path = OUTPUT) -> Path:
    """Draw the three panels and write them to ``output`` (PNG); return its path."""
    fig = Figure(figsize=(10, 12), constrained_layout=True)
    ax_psd, ax_paper, ax_crg = fig.subplots(3, 1)

    # (a) ISO 8608 classes
    n = np.geomspace(iso8608.DEFAULT_N_MIN, iso8608.DEFAULT_N_MAX, 200)
    colours = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.9, len(iso8608.ROAD_CLASSES)))
    for colour, road_class in zip(colours, iso8608.ROAD_CLASSES, strict=True):
        ax_psd.loglog(n, iso8608.displacement_psd(n, road_class), color=colour,
                      label=f"class {road_class} (mean)")
    _, z_demo = iso8608.synthesize_profile("C", PSD_DEMO_LENGTH, PSD_DEMO_SEED,
                                           spacing=PSD_DEMO_SPACING)
    n_w, psd_w = welch(z_demo, fs=1.0 / PSD_DEMO_SPACING, nperseg=PSD_NPERSEG)
    band = (n_w >= iso8608.DEFAULT_N_MIN) & (n_w <= iso8608.DEFAULT_N_MAX)
    ax_psd.loglog(n_w[band], psd_w[band], color="tab:red", lw=0.6, alpha=0.7,
                  label=f"Welch PSD of a synthesised class C profile ({PSD_DEMO_LENGTH:.0f} m)")
    ax_psd.set_xlabel("spatial frequency n (cycles/m)")
    ax_psd.set_ylabel("displacement PSD $G_d(n)$ (m$^3$)")
    ax_psd.set_title("(a) ISO 8608 road classes: $G_d(n) = G_d(n_0)\\,(n/n_0)^{-2}$, "
                     "$n_0$ = 0.1 cycles/m")
    ax_psd.grid(True, which="both", alpha=0.3)
    ax_psd.legend(fontsize=8, ncol=3, loc="upper right")

    # (b) stand-ins for the paper's roads
    x_b, z_b = bumpy_random_road()
    x_s, z_s = rough_straight_lane()
    ax_paper.plot(x_b, METRES_TO_CM * z_b,
                  label="bumpy random road: ISO class C + 5 cm cosine bumps every 25 m")
    ax_paper.plot(x_s, METRES_TO_CM * z_s, label="rough straight lane: ISO class B")
    ax_paper.set_xlabel("distance x (m)")
    ax_paper.set_ylabel("height z (cm)")
    ax_paper.set_title("(b) Stand-ins for the paper's Carsim roads (Fig. 4)")
    ax_paper.grid(True, alpha=0.3)
    ax_paper.legend(fontsize=9, loc="upper left")
    seconds = ax_paper.secondary_xaxis(
        "top", functions=(lambda x: x / PAPER_SPEED, lambda t: t * PAPER_SPEED))
    seconds.set_xlabel(f"time at {PAPER_SPEED} m/s (s)")

    # (c) measured Belgian block
    x_c, z_c = read_crg_profile(BELGIAN_BLOCK)
    ax_crg.plot(x_c, METRES_TO_CM * z_c, color="tab:brown", lw=0.8,
                label="Belgian block (OpenCRG), v = 0 m, 0.01 m grid")
    ax_crg.set_xlabel("distance x = u - 730 m (m)")
    ax_crg.set_ylabel("height z (cm)")
    ax_crg.set_title("(c) Measured Belgian-block road "
                     "(data: DaimlerChrysler / ASAM e.V., Apache-2.0)")
    ax_crg.grid(True, alpha=0.3)
    ax_crg.legend(fontsize=9, loc="upper left")

    output = Path(output)
    fig.savefig(output, dpi=110)
    return output


if __name__ == "__main__":
    print(f"wrote {main()}")
