"""The FMUs under a hostile importer (issue 28), short version: seeded random call sequences
judged against the FMI 2.0 co-simulation state machine, bad values per variable, hostile
probes, load/unload cycles and determinism. Every batch runs in a subprocess, so a crash or a
hang fails one test instead of the run. The long version, with its figures, is
``python -m netpocket_sim reliability`` (docs/fmi_reliability_run.md).

What the checks are judged against: FMI 2.0.4 section 4.2.4 (the co-simulation state table
and the footnotes of fmi2SetXXX), section 2.1.3 (status codes), section 4.2.2 (fmi2DoStep),
encoded in tools/netpocket_sim/fmi_oracle.py independently of the FMUs' own call-sequence
table; for outputs, the project's rule that an OK step gives finite outputs.

"""

from __future__ import annotations

import random

import pytest

from netpocket_sim import fmi_oracle as fo
from netpocket_sim import reliability as rl
from netpocket_sim.reliability_run import run_items

#: Seconds without a return that count as a hang (the slowest legitimate item of this file,
#: an initialisation and two plant steps, takes well under one second).
TIMEOUT = 20.0
#: The same for the hostile probes (huge steps, far start times): short, to bound the CPU spent.
PROBE_TIMEOUT = 5.0
#: Sequences per FMU: about 2 ms each on the controller, 90 ms on the plant.
SEQUENCES = {"controller": 1500, "plant": 60}


@pytest.fixture(scope="module", params=["controller", "plant"])
def fmu(request):
    """(key, extracted folder, Target) of each FMU."""
    d = request.getfixturevalue(f"{request.param}_dir")
    return request.param, str(d), rl.Target(d)


# ---------------------------------------------------------------- the oracle itself


def test_oracle_follows_the_co_simulation_state_table():
    """Rows of FMI 2.0 section 4.2.4's table, and the transitions of section 2.1.3."""
    o = fo.Oracle()
    assert o.must_refuse("fmi2DoStep")  # instantiated: no fmi2DoStep
    assert o.must_refuse("fmi2GetReal")  # getters only from initialisation mode on
    assert o.must_refuse("fmi2SetupExperiment") is None
    o.after("fmi2EnterInitializationMode", fo.OK)
    o.after("fmi2ExitInitializationMode", fo.OK)
    assert o.states == {fo.STEP_COMPLETE} and o.must_refuse("fmi2DoStep") is None
    o.after("fmi2DoStep", fo.DISCARD)
    assert o.states == {fo.STEP_FAILED} and o.must_refuse("fmi2DoStep")
    assert o.must_refuse("fmi2Terminate") is None and o.must_refuse("fmi2GetRealStatus") is None
    o.after("fmi2GetReal", fo.ERROR_STATUS)  # any fmi2Error: the error state
    for fn in ("fmi2Reset", "fmi2GetReal", "fmi2SetFMUstate", "fmi2DeSerializeFMUstate", "fmi2GetFMUstate"):
        assert o.must_refuse(fn) is None, fn
    for fn in ("fmi2DoStep", "fmi2SetReal", "fmi2Terminate", "fmi2EnterInitializationMode"):
        assert o.must_refuse(fn), fn
    o.after("fmi2Reset", fo.FATAL_STATUS)
    assert all(o.must_refuse(fn) for fn in fo.ALLOWED)  # fatal: nothing but free


def test_oracle_settability_follows_the_fmi2_setxxx_footnotes():
    fixed = fo.Var("p", 1, "Real", "parameter", "fixed", "exact")
    tunable = fo.Var("k", 2, "Real", "parameter", "tunable", "exact")
    inp = fo.Var("u", 3, "Real", "input", "continuous", None)
    out = fo.Var("y", 4, "Real", "output", "continuous", None)
    assert fo.settable(fixed, fo.INSTANTIATED) and fo.settable(fixed, fo.INIT)
    assert not fo.settable(fixed, fo.STEP_COMPLETE)
    assert fo.settable(tunable, fo.STEP_COMPLETE) and fo.settable(inp, fo.STEP_COMPLETE)
    assert not any(fo.settable(out, s) for s in (fo.INSTANTIATED, fo.INIT, fo.STEP_COMPLETE))
    o = fo.Oracle()
    o.states = frozenset({fo.STEP_COMPLETE})
    assert o.must_refuse("fmi2SetReal", [fixed]) and o.must_refuse("fmi2SetReal", [None])
    assert o.must_refuse("fmi2SetReal", [tunable, inp]) is None


# ---------------------------------------------------------------- random call sequences


def _sequences(key: str, d: str, seed: int) -> dict:
    from netpocket_sim.reliability_run import summarise_sequences

    job = {"kind": "sequences", "dir": d, "profile": "standard", "max_steps": 30 if key == "controller" else 4}
    return summarise_sequences(run_items(job, list(range(seed, seed + SEQUENCES[key])), TIMEOUT))


@pytest.fixture(scope="module")
def sequences(fmu):
    key, d, _ = fmu
    return _sequences(key, d, seed=1000 * (key == "plant"))


def test_random_sequences_never_crash_hang_or_accept_an_illegal_call(sequences):
    """No crash, no hang, no fmi2OK for a call FMI 2.0 section 4.2.4 requires to refuse, every
    refusal with a message, every Real output readable and finite after an OK step."""
    s = sequences
    # Coverage: the sequences do reach stepping (many end in the error state first: a fifth of
    # the calls is any function, whatever the state).
    assert s["calls"] > 10 * s["sequences"] and s["steps"] >= s["sequences"] // 10, s
    assert not s["hangs"] and not s["crashes"], (s["hangs"], s["crashes"])
    for kind in ("accepted_illegal", "silent_refusal", "nan_after_ok", "outputs_unreadable"):
        assert s["findings"].get(kind, 0) == 0, [e for e in s["examples"] if e["kind"] == kind]
    # The largest wall time of a single call: a plant step of at most 0.05 s with up to 4
    # halvings; ten seconds would mean a call that no longer returns promptly.
    assert s["slowest_s"] < 10.0, s["slowest"]


def test_random_sequences_see_no_legal_call_refused(sequences):
    """A call FMI 2.0 section 4.2.4 allows in the state reached is never refused as an illegal
    call sequence; among them fmi2SetFMUstate and fmi2DeSerializeFMUstate after fmi2Error
    (section 2.1.3: the importer may restart from a state stored before the error)."""
    assert sequences["findings"].get("refused_legal", 0) == 0, sequences["examples"][:3]


# ---------------------------------------------------------------- bad values per variable


def _bad_values(fmu, pick) -> list[dict]:
    key, d, target = fmu
    cases = rl.bad_value_cases(target)
    chosen = [i for i, c in enumerate(cases) if pick(c)]
    out = run_items({"kind": "bad_values", "dir": d}, chosen, TIMEOUT)
    assert not out.hangs and not out.crashes, ([cases[h["item"]] for h in out.hangs], out.crashes)
    assert len(out.results) == len(chosen)
    return out.results


@pytest.fixture(scope="module")
def bad_value_sample(fmu):
    """A seeded sample of 24 bad-value cases (NaN, +-inf, negative, huge, zero) per FMU."""
    rng = random.Random(28)
    key, _, target = fmu
    keys = {(c["var"], c["label"], c["phase"]) for c in rl.bad_value_cases(target) if c["label"] not in ("min", "max")}
    sample = set(rng.sample(sorted(keys), 24))
    return _bad_values(fmu, lambda c: (c["var"], c["label"], c["phase"]) in sample)


def test_bad_values_never_crash_or_hang_and_non_finite_ones_are_refused_by_name(bad_value_sample):
    """No crash or hang (checked in `_bad_values`); NaN and +-inf are never valid physical
    values: each is refused at once, naming the variable."""
    for r in bad_value_sample:
        if r["label"] in ("nan", "+inf", "-inf"):
            assert r["refused_at"] == "fmi2SetReal" and r["names_variable"], r


def test_an_accepted_bad_value_gives_finite_outputs_after_every_ok_step(bad_value_sample):
    """A value the FMU accepts must give a physical state: after an OK step every Real output
    is readable and finite (a value that cannot must be refused with its name)."""
    assert all(r["finite"] for r in bad_value_sample), [r for r in bad_value_sample if not r["finite"]]


def test_every_refusal_of_a_bad_value_names_its_cause(bad_value_sample):
    """Every refusal's message names the variable set, or, for a discarded step, the condition
    it met with its values; discards are logged with loggingOn false too (the sample's
    instances log nothing else)."""
    unnamed = [r for r in bad_value_sample if not (r["names_variable"] or r["names_condition"])]
    assert not unnamed, unnamed[:3]


#: Start states in which the plant's Newton fails at every step length (issue 28: each took
#: more than 60 s in one fmi2DoStep): the net 1e5 m from the origin, a target thrown in at
#: 1,000 m/s along the pocket axis and across it, the spacecraft at 1,000 m/s.
EXTREME_STARTS = [("sc.r0[2]", "min"), ("target.v0[3]", "min"), ("target.v0[3]", "max"), ("sc.v0[3]", "max")]


def test_an_extreme_start_state_steps_promptly_or_discards_naming_the_condition(plant_dir):
    """Each step of such a start returns within a few seconds (the plant bounds the work its
    failed attempts spend in one fmi2DoStep); a discard names the condition it met."""
    target = rl.Target(plant_dir)
    cases = rl.bad_value_cases(target)
    chosen = [i for i, c in enumerate(cases) if (c["var"], c["label"]) in EXTREME_STARTS and c["phase"] == "start"]
    assert len(chosen) == len(EXTREME_STARTS)
    out = run_items({"kind": "bad_values", "dir": str(plant_dir)}, chosen, TIMEOUT)
    assert not out.hangs and not out.crashes, (out.hangs, out.crashes)
    for r in out.results:
        assert r["slowest_s"] < 10.0, (r["var"], r["label"], r["slowest_s"])
        assert r["refused_at"] is None or r["names_variable"] or r["names_condition"], r


def test_declared_bounds_are_accepted(fmu):
    """FMI 2.0 section 2.2.7: min and max are inclusive; a value at a declared bound is inside
    the range the FMU declares it is designed for (first 12 bounded variables per FMU, and
    every variable whose description states a constraint with another). The one exception
    is a constraint between variables, which min and max cannot express: a bound may be
    refused with the other variables at their starts only if the description of the variable
    or of the one the refusal names states the constraint ("jointly ...")."""
    bounded = sorted({c["var"] for c in rl.bad_value_cases(fmu[2]) if c["label"] in ("min", "max")})
    jointly = {v.name for v in fmu[2].md.modelVariables if "jointly" in (v.description or "")}
    names = set(bounded[:12]) | (jointly & set(bounded))
    results = _bad_values(fmu, lambda c: c["label"] in ("min", "max") and c["var"] in names)
    refused = [(r["var"], r["label"], r["message"][-120:]) for r in results if r["refused_at"] and not r["joint"]]
    assert not refused, refused


def test_a_refusal_is_joint_only_if_a_description_states_the_constraint(plant_dir):
    """The suite's classification of bound refusals, on the plant's own descriptions: a
    message naming a partner the description names is joint, one naming an unrelated variable
    or none is not."""
    t = rl.Target(plant_dir)
    assert rl.joint_refusal(t, "net.mesh_spacing", "parameter net.thread_diameter: 0.001 m threads do not fit")
    assert rl.joint_refusal(t, "sc.q0[2]", "parameter sc.q0[1..4]: quaternion norm 1.41 is not within 0.001 of 1")
    assert not rl.joint_refusal(t, "sc.mass", "parameter sc.mass: below its min")
    assert not rl.joint_refusal(t, "net.mesh_spacing", "parameter sc.mass: 0 kg")
    assert not rl.joint_refusal(t, "sc.v0[3]", "fmi2DoStep: step discarded at 0.005 s: newton: no convergence")


# ---------------------------------------------------------------- hostile probes


def _probe(d: str, probe: dict) -> dict:
    out = run_items({"kind": "probes", "dir": d}, [probe], PROBE_TIMEOUT)
    assert not out.crashes, out.crashes
    assert not out.hangs, f"{probe}: no return within {PROBE_TIMEOUT:g} s"
    return out.results[0]


def test_a_huge_communication_step_returns_promptly(fmu):
    """fmi2DoStep(0, 1e9 s): any status, but within the timeout."""
    _probe(fmu[1], {"h": 1e9})


def test_an_internal_step_at_its_floor_returns_promptly(plant_dir):
    _probe(str(plant_dir), {"set": {"solver.step": 5e-324}})


@pytest.mark.parametrize("t0", [2.0, 8.9])
def test_a_run_started_at_t0_takes_the_internal_steps_of_one_started_at_0(plant_dir, t0):
    """FMI 2.0 section 4.2.1 (fmi2SetupExperiment): the slave's time starts at startTime; the
    first step from t0 is the same physics as the first step from 0 (the plant is autonomous
    apart from its inputs), so it takes as many internal steps."""
    at0 = _probe(str(plant_dir), {"t0": 0.0})
    at = _probe(str(plant_dir), {"t0": t0})
    assert at["status"] == at0["status"] == "ok"
    assert at["internal_steps"] == at0["internal_steps"]


# ---------------------------------------------------------------- load/unload, determinism


def test_load_unload_cycles_leave_nothing_behind(fmu):
    """Load, instantiate, initialise, step, free, dlclose in one fresh process: the library
    is unmapped after every unload (/proc/self/maps) and resident memory grows by less than
    the 2 MiB issue 28 allows for 1,000 cycles."""
    key, d, _ = fmu
    n = 200 if key == "controller" else 25
    out = run_items({"kind": "cycles", "dir": d}, [n], 300.0)
    assert not out.hangs and not out.crashes, (out.hangs, out.crashes)
    r = out.results[0]
    assert r["still_mapped"] == 0 and not r["mapped_at_end"], r
    assert r["rss_growth_bytes"] < 2 * 2**20, r


def test_results_are_bit_identical_across_processes_instances_and_threads(fmu):
    key, d, _ = fmu
    threads = [1, 2, 4] if key == "plant" else []
    job = {"kind": "determinism", "dir": d, "steps": 5 if key == "plant" else 50, "h": 0.01}
    runs = [run_items(job, [threads], 300.0) for _ in range(2)]
    assert all(len(r.results) == 1 for r in runs), [(r.hangs, r.crashes) for r in runs]
    a, b = (r.results[0] for r in runs)
    assert a["digest"] == b["digest"], "two processes differ"
    assert all(c["same"] for c in a["checks"] + b["checks"]), a["checks"] + b["checks"]
