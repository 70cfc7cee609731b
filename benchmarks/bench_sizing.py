"""Benchmark: the method-(3) sweep of seed 4.4.3 (10 capacities x 4 initial SoCs x 21 speeds x
4 cycles, three chained cycles each: 10,080 cycle-runs), at the vehicle spec's 0.1 s step.

Baseline in the same process: FASTSim 3.1's hybrid (2016 Toyota Prius) on the WLTC, one run,
as the cost of doing the same sweep one simulation at a time with the fastest open tool of
this kind. Run: python benchmarks/bench_sizing.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from motor_design.pipeline import run_design
from motor_design.spec import load_spec
from maps.io import write_map_file
from vehicle.spec import build_plant, load_vehicle_spec
from vehicle.studies.battery_sizing import speed_sweep

from bench_vehicle import fastsim_times  # noqa: E402  (same folder)
from vehicle.cycles import load_cycle

ROOT = Path(__file__).resolve().parents[1]


def main():
    with tempfile.TemporaryDirectory() as tmp:
        spec, text = load_spec(ROOT / "examples" / "seed_48V.yaml")
        path = write_map_file(Path(tmp) / "maps.h5", run_design(spec, text).maps, text, "bench")
        v = load_vehicle_spec(ROOT / "examples" / "vehicle" / "c_suv_p4.yaml")
        v = v.model_copy(update={"rear_axle": v.rear_axle.model_copy(update={"motor_map": str(path)})})
        plant = build_plant(v)
    speed_sweep(v, plant, cycles=("nedc",), strings=[1], soc0=[0.5], speeds_kmh=[20], progress=False)  # compile
    t0 = time.perf_counter()
    sweep = speed_sweep(v, plant, progress=False)
    elapsed = time.perf_counter() - t0
    n = sweep.recovered.size * 3
    print(f"method-3 sweep: {n} cycle-runs in {elapsed:.1f} s, {elapsed / n * 1e3:.2f} ms per cycle-run (target: 30 s)")
    fs = fastsim_times(load_cycle("wltc_class3b")).get("FASTSim 3 hybrid (2016 Toyota Prius)")
    if fs:
        print(f"FASTSim 3 hybrid, one WLTC run: {fs * 1e3:.1f} ms; the sweep one run at a time: {fs * n:.0f} s "
              f"({fs * n / elapsed:.0f}x this sweep)")


if __name__ == "__main__":
    main()
