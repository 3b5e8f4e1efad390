#!/usr/bin/env python3
"""Writes a stamped 20 Hz TSS1 record of a known heave, independently of the project's code.

The heave is a sum of three sines (parameters in the file's header, which the test reads back);
each line is `<ISO 8601 time> <TSS1 telegram>` as loggers write them: heave in cm (positive up,
rounded to the cm), vertical acceleration in 0.0625 cm/s² steps (16-bit two's complement hex),
status 'F' (fully aided, settled), roll and pitch 0. No noise, no latency: the value of each
telegram is the heave at its time stamp.

    python3 scripts/make-tss1-record.py > crates/ahc-cli/tests/data/multisine-tss1-20hz.log
"""
import math
from datetime import datetime, timedelta, timezone

COMPONENTS = [(0.20, 9.0, 0.0), (0.10, 6.5, 1.0), (0.05, 12.0, 2.0)]  # (a m, T s, phase rad)
RATE_HZ = 20
DURATION_S = 120.0
START = datetime(2026, 1, 1, tzinfo=timezone.utc)


def heave(t):
    return sum(a * math.sin(2 * math.pi * t / T + p) for a, T, p in COMPONENTS)


def acc(t):
    return sum(-a * (2 * math.pi / T) ** 2 * math.sin(2 * math.pi * t / T + p) for a, T, p in COMPONENTS)


def tss1(h_m, a_m_s2):
    cm = round(h_m * 100)
    v = round(a_m_s2 / 0.0625e-2) & 0xFFFF
    sign = "-" if cm < 0 else " "
    return f":00{v:04X} {sign}{abs(cm):04d}F 0000  0000"


print("# A known heave written as stamped 20 Hz TSS1 by scripts/make-tss1-record.py (not by ahc).")
print("# known-heave: " + "; ".join(f"{a},{T},{p}" for a, T, p in COMPONENTS))
for n in range(int(DURATION_S * RATE_HZ) + 1):
    t = n / RATE_HZ
    stamp = (START + timedelta(seconds=t)).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"
    print(f"{stamp} {tss1(heave(t), acc(t))}")
