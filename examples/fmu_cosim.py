#!/usr/bin/env python3
"""Co-simulate the project's FMUs with FMPy: a scenario's heave (ahc-heave.fmu), the controller
task (ahc-controller.fmu) and the winch (ahc-winch.fmu), 1 ms a step, and score the load as
`ahc sim` does (zeta = 1 - RMS(load)/RMS(heave), delta_max = max |load| from eval_start_s on).

    ahc fmu --out target/fmu                # writes the three FMUs
    python3 examples/fmu_cosim.py --fmus target/fmu --scenario sine --controller adrc \
        --duration 60 --eval-start 10

Each step from t_k, in the group's own order (Gauss-Seidel): the controller takes the heave the
MRU gives at t_k and the winch's sensors at t_k and commands tick k; the winch integrates
[t_k, t_k+1] under that command and the true heave; then the heave source steps. That is
`ahc sim`'s order, and its trace comes out bit for bit. `--jacobi` gives every FMU the outputs of
the step before instead, as a Jacobi master does: the command reaches the winch one tick late.

`--check-refusals` sets parameters through FMI that the task refuses (outside a domain, an
output limit past the winch's envelope, a PID gain on an ADRC) and checks each is fmi2Error
with its reason in the log; and that an admissible retune is taken between steps.
`--check-operator` makes the operator's requests through FMI (lower, a refused one, stop).
Needs: pip install fmpy.
"""

import argparse
import ctypes
import json
import sys
import time

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

STEP = 0.001
TRACE_COLUMNS = (
    "t_s heave_m heave_measured_m load_m payout_m piston_m winch_speed_rad_s pressure_pa "
    "tension_n valve_a winch_speed_ref_rad_s piston_ref_m hydraulic_power_w"
).split()

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


# Each instance's log lines, by instance name. FMPy's logger proxy (which formats the FMU's
# printf-style messages) holds one target for the process, so one callback serves every instance.
LOGS = {}


def _logger(_env, name, status, category, message):
    LOGS.setdefault(name.decode(), []).append((status, category.decode(), message.decode()))


_CALLBACKS = fmi2CallbackFunctions()
_CALLBACKS.logger = fmi2CallbackLoggerTYPE(_logger)
_CALLBACKS.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
_CALLBACKS.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
addLoggerProxy(ctypes.byref(_CALLBACKS))


class Unit:
    """One FMU instance, its variables by name, and the lines it logged."""

    def __init__(self, path, name):
        md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log = LOGS.setdefault(name, [])
        self.log.clear()
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(path),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=_CALLBACKS, loggingOn=True)

    def refs(self, *names):
        return [self.vr[n] for n in names]

    def start(self, stop_s, strings=None):
        self.fmu.setupExperiment(startTime=0.0, stopTime=stop_s)
        self.fmu.enterInitializationMode()
        for name, value in (strings or {}).items():
            self.fmu.setString([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def cosimulate(fmus, scenario, controller, duration_s, eval_start_s, jacobi, trace, on_step=None):
    """Runs the three FMUs for duration_s; returns (zeta, delta_max_m, steps). on_step(k, ctl,
    winch), if given, is called before each step's controller."""
    heave = Unit(f"{fmus}/ahc-heave.fmu", "heave")
    ctl = Unit(f"{fmus}/ahc-controller.fmu", "controller")
    winch = Unit(f"{fmus}/ahc-winch.fmu", "winch")
    heave.start(duration_s, {"scenario": scenario})
    ctl.start(duration_s, {"controller": controller})
    winch.start(duration_s)

    h_out = heave.refs("heave_m", "heave_rate_m_s", "heave_acc_mid_m_s2", "measured_heave_m",
                       "measured_heave_rate_m_s", "measured_heave_acc_m_s2")
    h_valid = heave.refs("measured_valid")
    w_out = winch.refs("payout_m", "winch_speed_rad_s", "piston_m", "tension_n", "pressure_pa",
                       "load_below_m", "hydraulic_power_w")
    w_wd, w_applied = winch.refs("drive_watchdog"), winch.refs("valve_applied_a")
    c_in = ctl.refs("heave_m", "heave_rate_m_s", "heave_acc_m_s2", "payout_m",
                    "winch_speed_rad_s", "piston_m", "tension_n")
    c_flags = ctl.refs("heave_valid", "drive_watchdog")
    c_out = ctl.refs("valve_a", "winch_speed_ref_rad_s", "piston_ref_m")
    c_brake, c_tick = ctl.refs("brake_request"), ctl.refs("command_tick")
    w_in = winch.refs("valve_a", "heave_m", "heave_rate_m_s", "heave_acc_mid_m_s2")
    w_brake, w_tick = winch.refs("brake_request"), winch.refs("command_tick")

    def command():
        return (ctl.fmu.getReal(c_out), ctl.fmu.getInteger(c_brake), ctl.fmu.getInteger(c_tick))

    held = command()  # a Jacobi master's command: the controller's outputs of the step before
    n = round(duration_s / STEP)
    sum_load2 = sum_heave2 = 0.0
    samples, delta_max = 0, 0.0
    for k in range(n):
        t = k * STEP
        hv = heave.fmu.getReal(h_out)
        y = winch.fmu.getReal(w_out)
        ctl.fmu.setReal(c_in, [hv[3], hv[4], hv[5], y[0], y[1], y[2], y[3]])
        ctl.fmu.setBoolean(c_flags, [heave.fmu.getBoolean(h_valid)[0],
                                     winch.fmu.getBoolean(w_wd)[0]])
        if on_step is not None:
            on_step(k, ctl, winch)
        ctl.fmu.doStep(t, STEP)
        fresh = command()
        (u, brake, tick), held = (held, fresh) if jacobi else (fresh, fresh)
        winch.fmu.setReal(w_in, [u[0], hv[0], hv[1], hv[2]])
        winch.fmu.setInteger(w_brake, brake)
        winch.fmu.setInteger(w_tick, tick)
        winch.fmu.doStep(t, STEP)
        heave.fmu.doStep(t, STEP)
        load = hv[0] - y[5]
        if trace is not None:
            row = [t, hv[0], hv[3], load, y[0], y[2], y[1], y[4], y[3],
                   winch.fmu.getReal(w_applied)[0], u[1], u[2], y[6]]
            trace.write(",".join(repr(x) for x in row) + "\n")
        if t >= eval_start_s:
            samples += 1
            sum_load2 += load * load
            sum_heave2 += hv[0] * hv[0]
            delta_max = max(delta_max, abs(load))
    for u in (heave, ctl, winch):
        u.close()
    m = max(samples, 1)
    zeta = 1.0 - (sum_load2 / m) ** 0.5 / (sum_heave2 / m) ** 0.5
    return zeta, delta_max, n


def expect_refused(unit, name, value, reason):
    """Sets name = value through FMI; it must fail with fmi2Error and `reason` in the log."""
    before = len(unit.log)
    try:
        unit.fmu.setReal([unit.vr[name]], [value])
    except FMICallException as e:
        lines = [m for (status, _c, m) in unit.log[before:] if status == 3]
        if e.status == 3 and any(reason in m for m in lines):
            return lines[-1]
        raise SystemExit(f"{name} = {value}: status {e.status}, log {lines}, no '{reason}'")
    raise SystemExit(f"{name} = {value} was taken; the task refuses it")


def check_refusals(fmus):
    """The task's refusals, through FMI."""
    said = []
    # Before the start: a parameter outside its domain fails the initialisation.
    c = Unit(f"{fmus}/ahc-controller.fmu", "refusals-at-start")
    c.fmu.setupExperiment(startTime=0.0, stopTime=1.0)
    c.fmu.enterInitializationMode()
    c.fmu.setReal([c.vr["adrc.outer.td_r"]], [-1.0])
    try:
        c.fmu.exitInitializationMode()
        raise SystemExit("adrc.outer.td_r = -1 was taken at the start")
    except FMICallException as e:
        assert e.status == 3, e.status
        said.append(c.log[-1][2])
    c.fmu.freeInstance()

    c = Unit(f"{fmus}/ahc-controller.fmu", "refusals")
    c.start(1.0, {"controller": "adrc"})
    for k in range(5):
        c.fmu.doStep(k * STEP, STEP)
    said.append(expect_refused(c, "adrc.outer.td_r", -1.0, "must be > 0"))
    said.append(expect_refused(c, "adrc.outer.limit", 1.0e4, "exceeds the plant's"))
    said.append(expect_refused(c, "pid.inner.kp", 1.0, "the running controller is of kind adrc"))
    said.append(expect_refused(c, "adrc.outer.h", 0.002, "fixed parameter"))
    # A refusal leaves the instance running, and an admissible retune is taken between steps.
    c.fmu.doStep(5 * STEP, STEP)
    r = c.vr["adrc.outer.td_r"]
    old = c.fmu.getReal([r])[0]
    c.fmu.setReal([r], [0.9 * old])
    if c.fmu.getReal([r])[0] != old:
        raise SystemExit("adrc.outer.td_r changed before the step that takes it")
    c.fmu.doStep(6 * STEP, STEP)
    new = c.fmu.getReal([r])[0]
    if new != 0.9 * old:
        raise SystemExit(f"adrc.outer.td_r: {old} -> {new} after the step, expected {0.9 * old}")
    said.append(f"adrc.outer.td_r {old} -> {new} taken between steps")
    c.close()
    return said


def check_operator(fmus):
    """The operator's requests through FMI, on the sine: lower at 0.05 m/s, a request too fast
    (refused: fmi2Warning, its reason in the log), stop; the winch pays out as asked."""
    said, seen = [], {}

    def request(ctl, n, kind, speed=0.0):
        r = ctl.refs("operator_request", "operator_kind")
        ctl.fmu.setInteger(r, [n, kind])
        ctl.fmu.setReal(ctl.refs("operator_speed_m_s"), [speed])

    def on_step(k, ctl, winch):
        if k == 2000:
            request(ctl, 1, 1, 0.05)
        elif k == 9000:
            seen["lowered"] = ctl.fmu.getReal(ctl.refs("payout_set_m"))[0]
            # The drum pays out the operator's payout plus the heave it compensates.
            seen["payout"] = (winch.fmu.getReal(winch.refs("payout_m"))[0]
                              - ctl.fmu.getReal(ctl.refs("heave_m"))[0])
            seen["answered"] = ctl.fmu.getInteger(ctl.refs("operator_answered"))[0]
            request(ctl, 2, 1, 10.0)
        elif k == 9002:
            seen["refused"] = ctl.fmu.getBoolean(ctl.refs("operator_refused"))[0]
            seen["warnings"] = [m for (st, _c, m) in ctl.log if st == 1]
            request(ctl, 3, 3)

    cosimulate(fmus, "sine", "adrc", 12.0, 10.0, False, None, on_step)
    if not (0.3 < seen["lowered"] < 0.4 and abs(seen["payout"] - seen["lowered"]) < 0.05):
        raise SystemExit(f"lowered: {seen}")
    said.append(f"lowered at 0.05 m/s for 7 s: payout set {seen['lowered']:.3f} m, the winch's "
                f"less the heave {seen['payout']:.3f} m (request {seen['answered']} answered)")
    if not seen["refused"] or not any("past the operator's limit" in w for w in seen["warnings"]):
        raise SystemExit(f"a lowering at 10 m/s was not refused: {seen}")
    said.append(f"warned: {seen['warnings'][-1]}")
    return said


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fmus", default="target/fmu", help="folder of the three .fmu files")
    p.add_argument("--scenario", default="sine")
    p.add_argument("--controller", default="adrc")
    p.add_argument("--duration", type=float, default=60.0, help="s")
    p.add_argument("--eval-start", type=float, default=10.0, help="s")
    p.add_argument("--jacobi", action="store_true", help="a Jacobi master's order")
    p.add_argument("--trace", help="write each step's row (CSV, full precision) here")
    p.add_argument("--validate", action="store_true", help="fmpy's validation of each FMU first")
    p.add_argument("--check-refusals", action="store_true")
    p.add_argument("--check-operator", action="store_true")
    a = p.parse_args()
    if a.validate:
        for name in ("ahc-heave", "ahc-controller", "ahc-winch"):
            problems = validate_fmu(f"{a.fmus}/{name}.fmu")
            if problems:
                raise SystemExit(f"{name}.fmu: {problems}")
            print(f"{name}.fmu: valid")
    if a.check_refusals:
        for line in check_refusals(a.fmus):
            print(f"refused or taken as expected: {line}")
        return
    if a.check_operator:
        for line in check_operator(a.fmus):
            print(f"operator: {line}")
        return
    trace = open(a.trace, "w") if a.trace else None
    t0 = time.monotonic()
    zeta, delta_max, n = cosimulate(a.fmus, a.scenario, a.controller, a.duration,
                                    a.eval_start, a.jacobi, trace)
    if trace is not None:
        trace.close()
    print(json.dumps({"scenario": a.scenario, "controller": a.controller,
                      "order": "jacobi" if a.jacobi else "gauss-seidel", "steps": n,
                      "zeta": zeta, "delta_max_m": delta_max,
                      "wall_s": round(time.monotonic() - t0, 2)}))


if __name__ == "__main__":
    sys.exit(main())
