"""What a hostile FMI importer does to an FMU, in one process: seeded random call sequences
judged by :mod:`netpocket_sim.fmi_oracle`, bad values per variable, load/unload cycles and
determinism. :mod:`netpocket_sim.reliability_run` runs these in subprocesses (a crash or a
hang ends a subprocess, not the run) and writes the report.

Each check returns plain data (JSON-ready dicts), so a subprocess can print it one line per
item. Every call goes through fmpy's low-level :class:`fmpy.fmi2.FMU2Slave`; a refused call
raises :class:`fmpy.fmi1.FMICallException` carrying the status.
"""

from __future__ import annotations

import gc
import hashlib
import math
import os
import random
import re
import struct
import threading
import time
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime

from . import fmi_oracle as fo
from .component import LogBook

#: Communication steps (s) of the standard profile: from a tenth of the plant's internal step
#: to ten of them.
STEPS = (1e-3, 2e-3, 5e-3, 0.01, 0.02, 0.05)
#: Steps the FMI 2.0 standard forbids (section 4.2.2: communicationStepSize > 0).
BAD_STEPS = (0.0, -0.01, math.nan, math.inf)
#: Steps far beyond any time scale of the models, and start times away from 0 (s): an
#: importer's mistake or probe, to which the FMU must answer promptly (issue 28).
HOSTILE_STEPS = (1e3, 1e9, 1e30, 1e300)
HOSTILE_STARTS = (2.0, 8.9, 1e9, -1.0)
#: Values each Real parameter and input is tried with (besides its declared bounds).
BAD_VALUES = {"nan": math.nan, "+inf": math.inf, "-inf": -math.inf, "negative": -1.0, "huge": 1e300, "zero": 0.0}


def _float(x) -> float | None:
    return None if x is None or x == "" else float(x)


class Target:
    """An extracted FMU: its variables (as :class:`fmi_oracle.Var`) and how to load it."""

    def __init__(self, unzip_dir: str | Path) -> None:
        self.dir = str(unzip_dir)
        self.md = read_model_description(self.dir)
        self.name = self.md.modelName
        self.vars = [
            fo.Var(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.start,
                   _float(v.min) if v.type in ("Real", "Integer") else None,
                   _float(v.max) if v.type in ("Real", "Integer") else None)
            for v in self.md.modelVariables
        ]
        self.by_vr = {(v.type, v.vr): v for v in self.vars}
        self.by_name = {v.name: v for v in self.vars}
        self.real_outputs = [v for v in self.vars if v.type == "Real" and v.causality == "output"]
        self.library = next(Path(self.dir, "binaries").rglob("*.so"))

    def of(self, type_: str, *causalities: str) -> list[fo.Var]:
        return [v for v in self.vars if v.type == type_ and (not causalities or v.causality in causalities)]

    def load(self, name: str = "reliability") -> FMU2Slave:
        return FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)


class Session:
    """One instance driven call by call: status, wall time and log lines of every call."""

    def __init__(self, target: Target, slave: FMU2Slave) -> None:
        self.target, self.slave, self.log = target, slave, LogBook()
        self.slave.instantiate(callbacks=self.log.callbacks, loggingOn=False)
        self.calls = 0
        self.slowest = (0.0, "")

    def call(self, fn: str, method: str, *args):
        """(status, value, wall time s, the log lines of the call)."""
        first = len(self.log.messages)
        t0 = time.perf_counter()
        try:
            value, status = getattr(self.slave, method)(*args), fo.OK
        except FMICallException as e:
            value, status = None, e.status
        dt = time.perf_counter() - t0
        self.calls += 1
        if dt > self.slowest[0]:
            self.slowest = (dt, fn)
        return status, value, dt, self.log.messages[first:]

    def free(self) -> None:
        self.slave.fmi2FreeInstance(self.slave.component)


# ------------------------------------------------------------------ random call sequences


class Sequence:
    """One seeded random call sequence, judged call by call."""

    def __init__(self, target: Target, slave: FMU2Slave, seed: int, profile: str, max_steps: int) -> None:
        self.t, self.rng, self.profile = target, random.Random(seed), profile
        self.seed, self.max_steps = seed, max_steps
        self.s = Session(target, slave)
        self.o = fo.Oracle()
        self.time = 0.0
        self.steps = 0
        self.handles: dict[int, object] = {}
        self.blobs: list[tuple[bytes, frozenset[str]]] = []
        self.findings: list[dict] = []

    def finding(self, kind: str, fn: str, detail: str) -> None:
        self.findings.append({"kind": kind, "fn": fn, "states": sorted(self.o.states), "detail": detail,
                              "seed": self.seed, "call": self.s.calls})

    def judged(self, fn: str, method: str, *args, variables=None, restored=None):
        """Calls `fn` and checks it against the oracle; returns (status, value)."""
        must = self.o.must_refuse(fn, variables)
        everywhere = self.o.allowed_everywhere(fn) and (variables is None or all(
            v is not None and all(fo.settable(v, s) for s in self.o.states) for v in variables))
        status, value, _, lines = self.s.call(fn, method, *args)
        if must and status in (fo.OK, fo.WARNING):
            self.finding("accepted_illegal", fn, must)
        if everywhere and status == fo.ERROR_STATUS and any("illegal call sequence" in m for m in lines):
            self.finding("refused_legal", fn, lines[-1])
        if status >= fo.DISCARD and not any(m.startswith(("[error]", "[discard]", "[fatal]")) for m in lines):
            self.finding("silent_refusal", fn, f"status {fo.STATUS_NAMES[status]} with no message")
        self.o.after(fn, status, restored)
        return status, value

    # -- argument choices

    def pick_var(self, type_: str) -> fo.Var | None:
        r = self.rng.random()
        if r < 0.04:
            return None  # a value reference that is not declared
        pool = self.t.of(type_)
        inputs = [v for v in pool if v.causality == "input"]
        if type_ == "Real" and inputs and r < 0.5:
            return self.rng.choice(inputs)
        return self.rng.choice(pool) if pool else None

    def value_for(self, v: fo.Var | None) -> float:
        if self.profile == "hostile" and self.rng.random() < 0.3:
            return self.rng.choice(list(BAD_VALUES.values()))
        start = _float(v.start) if v is not None else None
        if start is None:
            return self.rng.uniform(-1.0, 1.0)
        x = start * self.rng.uniform(0.8, 1.25) if start else self.rng.uniform(-0.1, 0.1)
        lo = v.min if v.min is not None else -math.inf
        hi = v.max if v.max is not None else math.inf
        return min(max(x, lo), hi)

    def step_size(self) -> float:
        r = self.rng.random()
        if r < 0.05:
            return self.rng.choice(BAD_STEPS)
        if self.profile == "hostile" and r < 0.15:
            return self.rng.choice(HOSTILE_STEPS)
        return self.rng.choice(STEPS)

    # -- actions

    def a_setup(self) -> None:
        t0 = self.rng.choice(HOSTILE_STARTS) if self.profile == "hostile" and self.rng.random() < 0.3 else 0.0
        stop = None if self.rng.random() < 0.7 else t0 + 5.0
        st, _ = self.judged("fmi2SetupExperiment", "setupExperiment", None, t0, stop)
        if st <= fo.WARNING:
            self.time = t0

    def a_simple(self, fn: str) -> None:
        method = fn[4].lower() + fn[5:]
        st, _ = self.judged(fn, method)
        if fn == "fmi2Reset" and st <= fo.WARNING:
            self.time, self.steps = 0.0, 0

    def a_do_step(self) -> None:
        if self.steps >= self.max_steps:
            return self.a_get_real()
        h = self.step_size()
        t = self.time if self.rng.random() < 0.92 else self.time + 0.5
        self.steps += 1
        st, _ = self.judged("fmi2DoStep", "doStep", t, h, self.rng.random() < 0.5)
        if st == fo.OK:
            self.time = t + h
            self.check_outputs()
        elif st == fo.DISCARD:
            s2, v, _, _ = self.s.call("fmi2GetRealStatus", "getRealStatus", fmi2LastSuccessfulTime)
            if s2 == fo.OK:
                self.time = v
        return None

    def check_outputs(self) -> None:
        """After an OK step every Real output is readable (stepComplete allows fmi2GetReal)
        and finite."""
        vrs = [v.vr for v in self.t.real_outputs]
        st, values, _, lines = self.s.call("fmi2GetReal", "getReal", vrs)
        if st != fo.OK:
            self.finding("outputs_unreadable", "fmi2GetReal", (lines or ["no message"])[-1])
        elif any(not math.isfinite(x) for x in values):
            bad = [v.name for v, x in zip(self.t.real_outputs, values) if not math.isfinite(x)]
            self.finding("nan_after_ok", "fmi2DoStep", ", ".join(bad[:5]))

    def a_get(self, type_: str) -> None:
        vs = [self.pick_var(type_) for _ in range(self.rng.randint(1, 4))]
        vrs = [v.vr if v is not None else 987654 for v in vs]
        self.judged(f"fmi2Get{type_}", f"get{type_}", vrs)

    def a_get_real(self) -> None:
        self.a_get("Real")

    def a_set(self, type_: str) -> None:
        v = self.pick_var(type_)
        vr = v.vr if v is not None else 987654
        if type_ == "Real":
            value = self.value_for(v)
        elif type_ == "Integer":
            lo = int(v.min) if v is not None and v.min is not None else 0
            hi = int(v.max) if v is not None and v.max is not None else 10
            start = int(v.start) if v is not None and v.start else lo
            value = min(max(start + self.rng.randint(-1, 1), lo), min(hi, lo + 64))
        elif type_ == "Boolean":
            value = self.rng.random() < 0.5
        else:
            value = ""  # the only vtk_dir that writes no files
        self.judged(f"fmi2Set{type_}", f"set{type_}", [vr], [value], variables=[v])

    def a_get_state(self) -> None:
        st, h = self.judged("fmi2GetFMUstate", "getFMUstate")
        if st <= fo.WARNING and h is not None:
            self.handles[id(h)] = h
            self.o.saved[id(h)] = self.o.states

    def a_set_state(self) -> None:
        if not self.handles:
            return self.a_get_state()
        key = self.rng.choice(list(self.handles))
        st, _ = self.judged("fmi2SetFMUstate", "setFMUstate", self.handles[key], restored=self.o.saved[key])
        return None

    def a_free_state(self) -> None:
        if not self.handles:
            return None
        key = self.rng.choice(list(self.handles))
        st, _ = self.judged("fmi2FreeFMUstate", "freeFMUstate", self.handles.pop(key))
        self.o.saved.pop(key)
        return None

    def a_serialize(self) -> None:
        if not self.handles:
            return self.a_get_state()
        key = self.rng.choice(list(self.handles))
        st, blob = self.judged("fmi2SerializeFMUstate", "serializeFMUstate", self.handles[key])
        if st <= fo.WARNING and blob is not None:
            self.blobs.append((bytes(blob), self.o.saved[key]))
        return None

    def a_deserialize(self) -> None:
        if not self.blobs:
            return self.a_serialize()
        blob, states = self.rng.choice(self.blobs)
        if self.rng.random() < 0.1:
            blob = blob[: len(blob) // 2]  # truncated: must be refused, not crash
        st, h = self.judged("fmi2DeSerializeFMUstate", "deSerializeFMUstate", blob)
        if st <= fo.WARNING and h is not None:
            self.handles[id(h)] = h
            self.o.saved[id(h)] = states
        return None

    def a_status(self) -> None:
        kind = self.rng.choice([("Status", 0), ("RealStatus", 2), ("IntegerStatus", 0),
                                ("BooleanStatus", 3), ("StringStatus", 1)])
        self.judged(f"fmi2Get{kind[0]}", f"get{kind[0]}", kind[1])

    def a_logging(self) -> None:
        cats = self.rng.choice([[], ["logAll"], ["logEvents"], ["noSuchCategory"]])
        self.judged("fmi2SetDebugLogging", "setDebugLogging", self.rng.random() < 0.5, cats)

    def a_derivatives(self) -> None:
        ins, outs = self.t.of("Real", "input"), self.t.real_outputs
        r = self.rng.random()
        if r < 0.4 and ins:
            self.judged("fmi2SetRealInputDerivatives", "setRealInputDerivatives",
                        [self.rng.choice(ins).vr], [1], [0.1])
        elif r < 0.8 and outs:
            self.judged("fmi2GetRealOutputDerivatives", "getRealOutputDerivatives", [self.rng.choice(outs).vr], [1])
        elif ins and outs:
            self.judged("fmi2GetDirectionalDerivative", "getDirectionalDerivative",
                        [outs[0].vr], [ins[0].vr], [1.0])

    def actions(self) -> list[tuple[float, object]]:
        """(weight, action) likely in the current state, so that sequences reach every state."""
        s = self.rng.choice(sorted(self.o.states))
        a = {
            fo.INSTANTIATED: [(3, self.a_setup), (4, lambda: self.a_simple("fmi2EnterInitializationMode")),
                              (3, lambda: self.a_set("Real")), (1, lambda: self.a_set("Integer"))],
            fo.INIT: [(5, lambda: self.a_simple("fmi2ExitInitializationMode")), (2, lambda: self.a_set("Real")),
                      (1, self.a_get_real)],
            fo.STEP_COMPLETE: [(8, self.a_do_step), (3, lambda: self.a_set("Real")), (2, self.a_get_real),
                               (1, self.a_get_state), (1, self.a_set_state), (0.5, self.a_serialize),
                               (0.5, self.a_deserialize), (0.5, lambda: self.a_simple("fmi2Terminate")),
                               (0.3, lambda: self.a_simple("fmi2Reset")), (0.5, self.a_status)],
            fo.STEP_FAILED: [(2, self.a_status), (2, self.a_set_state), (2, lambda: self.a_simple("fmi2Reset")),
                             (1, lambda: self.a_simple("fmi2Terminate")), (1, self.a_get_real)],
            fo.TERMINATED: [(3, lambda: self.a_simple("fmi2Reset")), (2, self.a_get_real), (1, self.a_get_state)],
            fo.ERROR: [(3, lambda: self.a_simple("fmi2Reset")), (2, self.a_set_state), (1, self.a_get_real)],
        }.get(s, [])
        return a or [(1, self.a_get_real)]

    def any_action(self):
        simple = ["fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                  "fmi2Terminate", "fmi2Reset", "fmi2CancelStep"]
        return self.rng.choice([
            self.a_setup, self.a_do_step, self.a_get_real, lambda: self.a_get("Integer"),
            lambda: self.a_get("Boolean"), lambda: self.a_get("String"), lambda: self.a_set("Real"),
            lambda: self.a_set("Integer"), lambda: self.a_set("Boolean"), lambda: self.a_set("String"),
            self.a_get_state, self.a_set_state, self.a_free_state, self.a_serialize, self.a_deserialize,
            self.a_status, self.a_logging, self.a_derivatives,
            lambda: self.a_simple(self.rng.choice(simple[:-1])),
            lambda: self.judged("fmi2CancelStep", "cancelStep"),
        ])

    def run(self, length: int) -> dict:
        try:
            for _ in range(length):
                if self.rng.random() < 0.8:
                    weights, acts = zip(*self.actions())
                    self.rng.choices(acts, weights)[0]()
                else:
                    self.any_action()()
            for h in self.handles.values():
                try:
                    self.s.slave.freeFMUstate(h)
                except FMICallException:
                    pass
        finally:
            self.s.free()
        return {"seed": self.seed, "calls": self.s.calls, "steps": self.steps,
                "slowest_s": self.s.slowest[0], "slowest_fn": self.s.slowest[1], "findings": self.findings}


def run_sequence(target: Target, slave: FMU2Slave, seed: int, profile: str = "standard",
                 max_steps: int = 4, length: tuple[int, int] = (5, 40)) -> dict:
    """One random sequence of `length` calls (a seeded number in the range) on a new instance
    of the loaded `slave`, freed at the end; returns its findings."""
    rng = random.Random(seed ^ 0x5EED)
    return Sequence(target, slave, seed, profile, max_steps).run(rng.randint(*length))


# ------------------------------------------------------------------ bad values per variable


def bad_value_cases(target: Target) -> list[dict]:
    """Every Real parameter and input with each of :data:`BAD_VALUES` and its declared finite
    bounds, set before initialisation; inputs and tunable parameters also between steps."""
    cases = []
    for v in target.of("Real", "parameter", "input"):
        values = dict(BAD_VALUES)
        if v.min is not None and math.isfinite(v.min):
            values["min"] = v.min
        if v.max is not None and math.isfinite(v.max):
            values["max"] = v.max
        phases = ["start"] + (["run"] if v.causality == "input" or v.variability == "tunable" else [])
        cases += [{"var": v.name, "label": k, "value": x, "phase": p} for p in phases for k, x in values.items()]
    return cases


def run_bad_value(target: Target, slave: FMU2Slave, case: dict, steps: int = 2, h: float = 0.01) -> dict:
    """Sets one bad value (case from :func:`bad_value_cases`), initialises and takes `steps`
    steps of `h` s; returns where it was refused and what was logged."""
    v = target.by_name[case["var"]]
    s = Session(target, slave)
    out = {**case, "value": repr(case["value"]), "refused_at": None, "status": "ok", "message": "", "finite": True}

    def attempt(fn: str, method: str, *args) -> bool:
        st, _, _, lines = s.call(fn, method, *args)
        if st >= fo.DISCARD and out["refused_at"] is None:
            out.update(refused_at=fn, status=fo.STATUS_NAMES[st], message=" | ".join(lines)[-1500:])
        return st <= fo.WARNING

    try:
        ok = attempt("fmi2SetupExperiment", "setupExperiment", None, 0.0, None)
        if case["phase"] == "start":
            ok = ok and attempt("fmi2SetReal", "setReal", [v.vr], [case["value"]])
        ok = ok and attempt("fmi2EnterInitializationMode", "enterInitializationMode")
        ok = ok and attempt("fmi2ExitInitializationMode", "exitInitializationMode")
        if case["phase"] == "run" and ok:
            ok = attempt("fmi2DoStep", "doStep", 0.0, h, True)
            ok = ok and attempt("fmi2SetReal", "setReal", [v.vr], [case["value"]])
        t = h if case["phase"] == "run" else 0.0
        for _ in range(steps if ok else 0):
            if not attempt("fmi2DoStep", "doStep", t, h, True):
                break
            t += h
            st, values, _, _ = s.call("fmi2GetReal", "getReal", [o.vr for o in target.real_outputs])
            out["finite"] = out["finite"] and st == fo.OK and all(math.isfinite(x) for x in values)
    finally:
        s.free()
    out["names_variable"] = out["refused_at"] is None or v.name.split("[")[0] in out["message"]
    # A discarded step (FMI 2.0 section 4.2.2: the step could succeed smaller) may instead name
    # the condition it met, with its values ("... discarded at 0.005 s: <condition>").
    out["names_condition"] = (out["status"] == "discard" and out["refused_at"] == "fmi2DoStep"
                              and re.search(r"discarded at \S+ s: .*\d", out["message"]) is not None)
    out["joint"] = out["refused_at"] is not None and joint_refusal(target, v.name, out["message"])
    out["slowest_s"] = s.slowest[0]
    return out


def joint_refusal(target: Target, var: str, message: str) -> bool:
    """Whether a refusal of `var` is one of a constraint between variables, which min and max
    cannot express: the description of `var` or of a variable the message names states the
    constraint ("jointly ..."), naming the other; or, for a component of an array (a quaternion,
    principal moments), `var`'s description states it and the message names the array."""
    descriptions = {v.name: v.description or "" for v in target.md.modelVariables}
    mine = descriptions.get(var, "")
    base = var.split("[")[0]
    if "jointly" in mine and "[" in var and re.search(rf"(?<![\w.]){re.escape(base)}(\[|:)", message):
        return True
    for other, text in descriptions.items():
        if other == var or other.split("[")[0] == base or other not in message:
            continue
        if ("jointly" in mine and other.split("[")[0] in mine) or ("jointly" in text and base in text):
            return True
    return False


# ------------------------------------------------------------------ load/unload cycles


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def mapped(library: Path) -> bool:
    """Whether `library` is mapped into this process (/proc/self/maps)."""
    return str(library) in Path("/proc/self/maps").read_text()


def load_unload_cycles(target: Target, cycles: int, steps: int = 1, warmup: int = 10) -> dict:
    """`warmup` + `cycles` times: load the library, instantiate, initialise, take `steps` steps
    of 0.01 s, terminate, free and unload (dlclose). Resident memory (RSS) is measured after
    the warm-up and at the end, with Python's own garbage collected each cycle."""
    still_mapped = 0
    before = 0
    t0 = time.perf_counter()
    for k in range(warmup + cycles):
        if k == warmup:
            before = rss_bytes()
            t0 = time.perf_counter()
        slave = target.load(f"cycle{k}")
        log = LogBook()
        slave.instantiate(callbacks=log.callbacks)
        if steps:
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            for i in range(steps):
                slave.doStep(i * 0.01, 0.01)
            slave.terminate()
        slave.freeInstance()  # fmpy: fmi2FreeInstance, then dlclose
        del slave, log
        gc.collect()
        still_mapped += k >= warmup and mapped(target.library)
    return {"fmu": target.name, "cycles": cycles, "steps": steps, "rss_growth_bytes": rss_bytes() - before,
            "still_mapped": int(still_mapped), "mapped_at_end": mapped(target.library),
            "seconds": time.perf_counter() - t0}


# ------------------------------------------------------------------ determinism


def bits(values) -> list[str]:
    """Exact bit patterns of floats (so that -0.0 and NaN payloads also compare)."""
    return [struct.pack("<d", x).hex() for x in values]


def scripted_run(target: Target, steps: int, h: float, seed: int = 7, start: dict | None = None,
                 slave: FMU2Slave | None = None) -> list[str]:
    """A run with seeded input values (within a tenth of each input's scale; quaternion
    inputs `q[..]` keep their start value, a unit quaternion), returning every Real output's
    bits after every step."""
    rng = random.Random(seed)
    own = slave is None
    slave = slave or target.load()
    s = Session(target, slave)
    inputs = [v for v in target.of("Real", "input") if not v.name.startswith("q[")]
    out: list[str] = []
    try:
        slave.setupExperiment(startTime=0.0)
        for name, x in (start or {}).items():
            v = target.by_name[name]
            (slave.setInteger if v.type == "Integer" else slave.setReal)([v.vr], [x])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        for k in range(steps):
            for v in inputs:
                base = _float(v.start) or 0.0
                slave.setReal([v.vr], [base + 0.1 * rng.uniform(-1, 1) * max(abs(base), 1.0)])
            slave.doStep(k * h, h)
            out += bits(slave.getReal([o.vr for o in target.real_outputs]))
    finally:
        s.free()
        if own:
            slave.freeLibrary()
    return out


def determinism_in_process(target: Target, steps: int, h: float, thread_counts: tuple[int, ...] = ()) -> dict:
    """The scripted run's outputs (a SHA-256 of their bits, to compare across processes) and
    whether they are bit-identical for a second instance, for each `solver.threads` count in
    `thread_counts`, and for four instances stepped at once from four threads."""
    ref = scripted_run(target, steps, h)
    checks = [{"what": f"{target.name}: a second instance in the same process", "same": scripted_run(target, steps, h) == ref}]
    for n in thread_counts:
        checks.append({"what": f"{target.name}: solver.threads = {n}",
                       "same": scripted_run(target, steps, h, start={"solver.threads": n}) == ref})
    outs: list = [None] * 4

    def run(i: int) -> None:
        outs[i] = scripted_run(target, steps, h)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    checks.append({"what": f"{target.name}: four instances stepped at once from four threads",
                   "same": all(o == ref for o in outs)})
    return {"digest": hashlib.sha256("".join(ref).encode()).hexdigest(), "values": len(ref), "checks": checks}


def run_probe(target: Target, slave: FMU2Slave, probe: dict) -> dict:
    """Initialises with start time `t0` (s) and the parameter values `set`, then one step of `h`
    s; returns the step's status, wall time and, where declared, the internal steps taken
    (`solver.steps`)."""
    t0, h = probe.get("t0", 0.0), probe.get("h", 0.01)
    s = Session(target, slave)
    out = {"probe": probe, "status": None, "step_s": None, "internal_steps": None, "message": ""}
    try:
        ok = s.call("fmi2SetupExperiment", "setupExperiment", None, t0, None)[0] <= fo.WARNING
        for name, x in probe.get("set", {}).items():
            ok = ok and s.call("fmi2SetReal", "setReal", [target.by_name[name].vr], [x])[0] <= fo.WARNING
        ok = ok and s.call("fmi2EnterInitializationMode", "enterInitializationMode")[0] <= fo.WARNING
        ok = ok and s.call("fmi2ExitInitializationMode", "exitInitializationMode")[0] <= fo.WARNING
        if ok:
            st, _, dt, lines = s.call("fmi2DoStep", "doStep", t0, h, True)
            out.update(status=fo.STATUS_NAMES[st], step_s=dt, message=" | ".join(lines)[-300:])
            steps = target.by_name.get("solver.steps")
            if st == fo.OK and steps is not None:
                out["internal_steps"] = s.slave.getInteger([steps.vr])[0]
        else:
            out.update(status="refused before the step", message=s.log.tail(2)[-300:])
    finally:
        s.free()
    return out
