#!/usr/bin/env python3
# Issue 30: an operated run's landings, from its trace.csv: when the task took the load for landed
# and lifted it off (the trace's tension_set_n leaving 0 and returning), the touchdown's speed (the
# load's earth-frame speed at the first tick (of the 20 s before) within 1 mm of where it rests, as
# tests/vessel.rs takes it), and the tension against the set-point once its ramp is done (from 10 s
# after the landing to the lift-off's request, or the set-point's last change).
# Usage: scripts/landing.py RUN_DIR
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1] + "/trace.csv")))
col = lambda k: [float(r[k]) for r in rows]
t, load, T, setp = col("t_s"), col("load_m"), col("tension_n"), col("tension_set_n")
landed = [i for i in range(1, len(rows)) if setp[i] > 0 and setp[i - 1] == 0]
lifted = [i for i in range(1, len(rows)) if setp[i] == 0 and setp[i - 1] > 0]
print(f"tension over the run {min(T):.0f}-{max(T):.0f} N")
for n, a in enumerate(landed):
    b = next((j for j in lifted if j > a), len(rows))
    rest = load[min(a + 5000, b - 1)]
    touch = next(i for i in range(max(1, a - 20000), a + 1) if load[i] <= rest + 1e-3)
    speed = (load[touch - 1] - load[touch]) / (t[touch] - t[touch - 1])
    held = [i for i in range(a + 10000, b) if setp[i] == setp[a + 10000]]
    err = [T[i] / setp[i] - 1 for i in held]
    print(f"landing {n + 1}: touchdown {t[touch]:.3f} s at {speed:.3f} m/s, taken for landed at {t[a]:.3f} s,"
          f" lifted off at {t[b] if b < len(rows) else float('nan'):.3f} s")
    if held:
        print(f"  held at {setp[held[0]]:.0f} N for {t[held[-1]] - t[held[0]]:.1f} s:"
              f" {100 * min(err):+.2f} / {100 * max(err):+.2f} %, tension {min(T[i] for i in held):.0f}-{max(T[i] for i in held):.0f} N")
if not landed:
    print("never taken for landed")
