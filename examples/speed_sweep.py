"""A speed sweep from Python: the peak contact force of a wheel flat against speed, and a speed limit.

Runs the Fig. 7 curve (a 72 mm x 0.6 mm rounded flat, 100 kN wheel, four flat passages a run) for
the vehicle model and the wheel alone, plots it with matplotlib, then finds the speed at which
the impact of a fresh 60 mm flat first passes 350 kN.

    pip install ./crates/python matplotlib
    python examples/speed_sweep.py            # writes speed_sweep.png beside this file
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt

import wheelflat

study = {
    "name": "speed-sweep",
    "base": {"flat_shape": "rounded", "flat_length_m": 0.072, "flat_depth_m": 0.0006, "flat_passages": 4},
    "grid": {
        "vehicle_model": ["vehicle", "wheel_only"],
        "speed_m_s": {"start": 2.0, "stop": 40.0, "step": 1.0},
    },
}

# The peaks table as Arrow; pandas for the plot.
peaks = wheelflat.sweep(study).to_pandas()
fig, ax = plt.subplots(figsize=(7, 4))
for model, rows in peaks.groupby("vehicle_model"):
    ax.plot(rows["speed_m_s"], rows["peak_force_n"] / 1e3, marker=".", label=model)
ax.axhline(350, color="grey", linestyle="--", label="350 kN")
ax.set_xlabel("speed (m/s)")
ax.set_ylabel("maximum contact force (kN)")
ax.set_title("72 mm x 0.6 mm rounded flat, 100 kN wheel")
ax.legend()
png = Path(__file__).with_name("speed_sweep.png")
fig.savefig(png, dpi=120, bbox_inches="tight")
worst = peaks.loc[peaks["peak_force_n"].idxmax()]
print(f"highest peak: {worst.peak_force_n / 1e3:.1f} kN at {worst.speed_m_s} m/s ({worst.vehicle_model}); chart {png}")

# A speed limit: the highest speed at which a fresh 60 mm flat stays at or below 350 kN.
limits = wheelflat.limit(
    {"name": "limit-60mm", "base": {"flat_shape": "fresh", "flat_passages": 4}, "grid": {"flat_length_m": [0.06]}},
    {"parameter": "speed_m_s", "from": 5, "to": 50, "resolution": 0.5, "tolerance": 0.05,
     "field": "peak_force_n", "threshold": 350e3},
)
row = limits.to_pylist()[0]
print(f"speed limit for a fresh 60 mm flat: {row['limit_value']:.2f} m/s ({row['limit_value'] * 3.6:.0f} km/h), {row['status']}")

# The same question by hand, one case at a time: simulate is cheap enough for an optimiser's loop.
r = wheelflat.simulate(flat_shape="fresh", flat_length_m=0.06, flat_passages=4, speed_m_s=row["limit_value"])
print(f"check at the limit: {r.summary['peak_force_n'] / 1e3:.1f} kN")
