"""The reliability suite's runs in subprocesses, and its report.

The parent hands a batch of items (sequence seeds, bad-value cases, ...) to a worker
subprocess (``python -m netpocket_sim.reliability_run WORKER_JSON``), which prints one JSON
line when it begins an item and one with the item's result. An item that has not finished
after ``timeout`` s of wall time is a hang: the worker is killed and a new one continues with
the next item; a worker that dies inside an item is a crash. So neither ends the run, and each
is reported with the item (a seed reproduces a sequence).
"""

from __future__ import annotations

import json
import math
import os
import re
import select
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import extract

#: Items a worker runs before it is replaced by a fresh process (bounds what one process
#: accumulates; the load/unload cycles measure that separately).
BATCH = 500


@dataclass
class Outcome:
    """The results of a list of items, and the items that hung or crashed."""

    results: list[dict] = field(default_factory=list)
    hangs: list[dict] = field(default_factory=list)
    crashes: list[dict] = field(default_factory=list)
    seconds: float = 0.0


def _worker_command(job: dict) -> list[str]:
    return [sys.executable, "-m", "netpocket_sim.reliability_run", json.dumps(job)]


def run_items(job: dict, items: list, timeout: float, nice: int = 0, progress=None) -> Outcome:
    """Runs `items` of `job` (see :func:`worker`) in worker subprocesses, `BATCH` at a time,
    at niceness `nice`; an item exceeding `timeout` s is a hang, a worker dying a crash."""
    out = Outcome()
    t_start = time.perf_counter()
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    pending = list(items)
    while pending:
        batch, pending = pending[:BATCH], pending[BATCH:]
        cmd = _worker_command({**job, "items": batch})
        if nice:
            cmd = ["nice", "-n", str(nice)] + cmd
        # stderr to a file: a worker that writes much there must not block on a full pipe.
        errors = tempfile.TemporaryFile(mode="w+")
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=errors, env=env)
        fd = proc.stdout.fileno()
        done, current, deadline, buf = 0, None, time.monotonic() + timeout, b""
        while True:
            if b"\n" not in buf:
                # Unbuffered reads: a buffered reader could hold a line that select no
                # longer reports, and the wait would count against the wrong item.
                ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
                if not ready:
                    proc.kill()
                    proc.wait()
                    out.hangs.append({"item": current, "timeout_s": timeout})
                    break
                chunk = os.read(fd, 1 << 16)
                if not chunk:
                    proc.wait()
                    if done < len(batch):
                        errors.seek(0)
                        out.crashes.append({"item": current, "returncode": proc.returncode,
                                            "stderr": errors.read()[-2000:]})
                    break
                buf += chunk
                continue
            line, buf = buf.split(b"\n", 1)
            msg = json.loads(line)
            if "begin" in msg:
                current = msg["begin"]
                deadline = time.monotonic() + timeout
            else:
                out.results.append(msg["result"])
                done += 1
                if progress:
                    progress(len(out.results), len(items))
        # The items after the one that hung or crashed go to a fresh worker.
        rest = batch[done + (1 if done < len(batch) else 0):]
        pending = rest + pending
        proc.stdout.close()
        errors.close()
    out.seconds = time.perf_counter() - t_start
    return out


def worker(job: dict) -> None:
    """Runs the items of `job` in this process, printing a begin and a result line per item.
    job: {"kind": "sequences"|"bad_values"|"cycles"|"determinism", "dir": extracted FMU, ...}."""
    from . import reliability as rl

    target = rl.Target(job["dir"])
    slave = target.load() if job["kind"] in ("sequences", "bad_values", "probes") else None
    cases = rl.bad_value_cases(target) if job["kind"] == "bad_values" else None
    for item in job["items"]:
        print(json.dumps({"begin": item}), flush=True)
        if job["kind"] == "sequences":
            r = rl.run_sequence(target, slave, item, job.get("profile", "standard"), job.get("max_steps", 4))
        elif job["kind"] == "bad_values":
            r = rl.run_bad_value(target, slave, cases[item])
        elif job["kind"] == "cycles":
            r = rl.load_unload_cycles(target, item, job.get("steps", 1))
        elif job["kind"] == "probes":
            r = rl.run_probe(target, slave, item)
        else:
            r = rl.determinism_in_process(target, job["steps"], job["h"], tuple(item))
        print(json.dumps({"result": r}), flush=True)


class Fmus:
    """The FMUs extracted once into a temporary folder, by model name."""

    def __init__(self, fmus: list[Path]) -> None:
        self.root = Path(tempfile.mkdtemp(prefix="netpocket reliability "))
        self.dirs: dict[str, str] = {}
        for f in fmus:
            d = self.root / Path(f).stem
            extract(str(f), str(d))
            self.dirs[Path(f).stem] = str(d)

    def close(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)


def probes_for(name: str) -> list[dict]:
    """The hostile probes of issue 28: huge communication steps, start times away from 0 and,
    for the plant, an internal step at its declared floor."""
    items = [{"h": h} for h in (1e3, 1e9, 1e30, 1e300)]
    items += [{"t0": t0} for t0 in (0.0, 2.0, 8.9, 1e9, -1.0)]
    if name == "NetPocket":
        items.append({"set": {"solver.step": 5e-324}})
    return items


def _probe_label(p: dict) -> str:
    if "h" in p:
        return f"doStep(0, {p['h']:g})"
    if "t0" in p:
        return f"start time {p['t0']:g} s, doStep(t0, 0.01)"
    return ", ".join(f"{k} = {v:g}" for k, v in p["set"].items()) + ", doStep(0, 0.01)"


@dataclass
class SuiteOptions:
    """What :func:`run_suite` runs (the long command's defaults: at least 50,000 sequences)."""

    fmu_dir: Path
    sequences: dict[str, int] = field(default_factory=lambda: {"AttitudeController": 47_500, "NetPocket": 2_500})
    profile: str = "standard"
    seed: int = 0
    timeout: float = 60.0
    bad_values: bool = True
    cycles: dict[str, int] = field(default_factory=lambda: {"AttitudeController": 1000, "NetPocket": 1000})
    determinism_steps: dict[str, int] = field(default_factory=lambda: {"AttitudeController": 200, "NetPocket": 10})
    nice: int = 19
    max_steps: dict[str, int] = field(default_factory=lambda: {"AttitudeController": 30, "NetPocket": 4})


def run_suite(o: SuiteOptions, log=print) -> dict:
    """Every check of the suite on both FMUs of `o.fmu_dir`; the figures of the report."""
    from . import reliability as rl

    names = ["AttitudeController", "NetPocket"]
    fmus = Fmus([Path(o.fmu_dir) / f"{n}.fmu" for n in names])
    figures: dict = {"sequences": {}, "bad_values": {}, "probes": [], "cycles": [], "determinism": []}
    try:
        for n in names:
            d = fmus.dirs[n]
            k = o.sequences.get(n, 0)
            if k:
                log(f"{n}: {k:,} random sequences ({o.profile})")
                job = {"kind": "sequences", "dir": d, "profile": o.profile, "max_steps": o.max_steps[n]}
                seeds = list(range(o.seed, o.seed + k))
                out = run_items(job, seeds, o.timeout, o.nice)
                figures["sequences"][f"{n}/{o.profile}"] = summarise_sequences(out)
            if o.bad_values:
                cases = rl.bad_value_cases(rl.Target(d))
                log(f"{n}: {len(cases)} bad-value cases")
                out = run_items({"kind": "bad_values", "dir": d}, list(range(len(cases))), o.timeout, o.nice)
                figures["bad_values"][n] = summarise_bad_values(out, cases)
            probes = probes_for(n)
            out = run_items({"kind": "probes", "dir": d}, probes, o.timeout, o.nice)
            hung = {json.dumps(h["item"], sort_keys=True) for h in out.hangs}
            by_probe = {json.dumps(r["probe"], sort_keys=True): r for r in out.results}
            for p in probes:
                key = json.dumps(p, sort_keys=True)
                r = by_probe.get(key)
                if key in hung:
                    text = f"hang (no return within {o.timeout:g} s)"
                elif r is None:
                    text = "crash"
                else:
                    text = f"{r['status']} after {_fmt_s(r['step_s'] or 0.0)}"
                    if r["internal_steps"] is not None:
                        text += f", {r['internal_steps']} internal steps"
                figures["probes"].append({"fmu": n, "probe": _probe_label(p), "result": text})
            if o.cycles.get(n):
                log(f"{n}: {o.cycles[n]} load/unload cycles")
                out = run_items({"kind": "cycles", "dir": d}, [o.cycles[n]], max(o.timeout, 3600.0), o.nice)
                figures["cycles"] += out.results
            threads = (1, 2, 4) if n == "NetPocket" else ()
            job = {"kind": "determinism", "dir": d, "steps": o.determinism_steps[n], "h": 0.01}
            runs = [run_items(job, [list(threads)], max(o.timeout, 600.0), o.nice) for _ in range(2)]
            if not all(r.results for r in runs):
                failed = [h for r in runs for h in r.hangs + r.crashes]
                figures["determinism"].append({"what": f"{n}: the scripted run did not finish: {failed}"[:300],
                                               "same": False})
            else:
                runs = [r.results for r in runs]
                a, b = runs[0][0], runs[1][0]
                figures["determinism"] += a["checks"]
                figures["determinism"].append({"what": f"{n}: two processes ({a['values']:,} values)",
                                               "same": a["digest"] == b["digest"]})
    finally:
        fmus.close()
    return figures


# ------------------------------------------------------------------ aggregation and report


def summarise_sequences(o: Outcome) -> dict:
    """Counts over sequence results: calls, findings by kind, the slowest call."""
    kinds = Counter(f["kind"] for r in o.results for f in r["findings"])
    slow = max(o.results, key=lambda r: r["slowest_s"], default=None)
    examples: dict[str, dict] = {}
    for r in o.results:
        for f in r["findings"]:
            examples.setdefault(f"{f['kind']} {f['fn']} {'/'.join(f['states'])}", f)
    return {
        "sequences": len(o.results) + len(o.hangs) + len(o.crashes),
        "completed": len(o.results),
        "calls": sum(r["calls"] for r in o.results),
        "steps": sum(r["steps"] for r in o.results),
        "hangs": o.hangs, "crashes": o.crashes,
        "findings": dict(kinds),
        "examples": list(examples.values())[:20],
        "slowest_s": slow["slowest_s"] if slow else 0.0,
        "slowest": f"{slow['slowest_fn']} (seed {slow['seed']})" if slow else "",
        "seconds": o.seconds,
    }


def summarise_bad_values(o: Outcome, cases: list[dict]) -> dict:
    """Per bad-value case: refused or accepted, message naming its cause (the variable, or for
    a discarded step the condition), finite outputs; declared bounds refused, split into those
    a constraint between variables explains, the other refusals of the value (at fmi2SetReal
    or at initialisation) and the values accepted whose steps were then discarded."""
    res = o.results
    bounds = [r for r in res if r["label"] in ("min", "max") and r["refused_at"] is not None]
    discarded = [r for r in bounds if not r["joint"] and r["refused_at"] == "fmi2DoStep"]
    return {
        "cases": len(cases),
        "hangs": [{**h, "case": cases[h["item"]] if h["item"] is not None else None} for h in o.hangs],
        "crashes": [{**c, "case": cases[c["item"]] if c["item"] is not None else None} for c in o.crashes],
        "refused": sum(r["refused_at"] is not None for r in res),
        "accepted": sum(r["refused_at"] is None for r in res),
        "unnamed_refusals": [r for r in res if not (r["names_variable"] or r["names_condition"])],
        "condition_named": sum(not r["names_variable"] and r["names_condition"] for r in res),
        "nonfinite_after_ok": [r for r in res if not r["finite"]],
        "bounds_refused_joint": [r for r in bounds if r["joint"]],
        "bounds_refused": [r for r in bounds if not r["joint"] and r not in discarded],
        "bounds_step_discarded": discarded,
        "slowest_s": max((r["slowest_s"] for r in res), default=0.0),
        "seconds": o.seconds,
    }


def _reason(message: str, width: int = 200) -> str:
    """The reason a refusal's log gives: its last message without the status and category
    prefixes ("[discard] [logStatusDiscard] fmi2DoStep: step ... discarded at ... s: "), at
    most `width` characters."""
    last = message.split(" | ")[-1]
    last = re.sub(r"^(\[\w+\] )+", "", last)
    last = re.sub(r"^fmi2\w+: step \S+ s \+ \S+ s discarded at \S+ s: ", "", last)
    return (last[:width - 3] + "...") if len(last) > width else (last or "(no message)")


def _fmt_s(x: float) -> str:
    return f"{x * 1e3:.1f} ms" if x < 1 else f"{x:.2f} s"


def report_markdown(figures: dict) -> str:
    """docs/fmi_reliability_run.md from the figures of :func:`netpocket_sim.cli` reliability."""
    lines = [
        "# FMI reliability: the FMUs under a hostile importer",
        "",
        f"Run on {figures['date']} at commit {figures['commit']} with "
        f"`{figures['command']}` ({figures['wall_s']:.0f} s of wall time, at niceness "
        f"{figures['nice']}). What each check is judged against: FMI 2.0.4 section 4.2.4 (the "
        "co-simulation state table and the fmi2SetXXX footnotes), section 2.1.3 (status codes), "
        "and for outputs the project's rule that an OK step gives finite outputs; see "
        "`tools/netpocket_sim/fmi_oracle.py`.",
        "",
        "## Random call sequences",
        "",
        "Seeded random sequences of 5-40 calls on a new instance each (fmpy `FMU2Slave`, up to "
        f"{BATCH} sequences per subprocess); 80 % of the calls likely in the state reached, 20 % "
        "any function; a hang is a sequence that does not return within the timeout.",
        "",
        "| FMU | profile | sequences | calls | doStep | hangs | crashes | accepted illegal | "
        "legal refused | silent refusals | NaN after OK | largest call |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for key, s in figures["sequences"].items():
        f = s["findings"]
        lines.append(
            f"| {key.split('/')[0]} | {key.split('/')[1]} | {s['sequences']:,} | {s['calls']:,} | {s['steps']:,} | "
            f"{len(s['hangs'])} | {len(s['crashes'])} | {f.get('accepted_illegal', 0)} | "
            f"{f.get('refused_legal', 0)} | {f.get('silent_refusal', 0)} | "
            f"{f.get('nan_after_ok', 0) + f.get('outputs_unreadable', 0)} | "
            f"{_fmt_s(s['slowest_s'])}, {s['slowest']} |"
        )
    examples = [e for s in figures["sequences"].values() for e in s["examples"]]
    if examples:
        lines += ["", "Findings (one example per kind, function and state; the seed reproduces it):", ""]
        lines += [f"- {e['kind']}: {e['fn']} in {'/'.join(e['states'])}, seed {e['seed']}, call "
                  f"{e['call']}: {e['detail'][:200]}" for e in examples[:20]]
    for key, s in figures["sequences"].items():
        for h in s["hangs"][:5]:
            lines.append(f"- hang: {key}, seed {h['item']} (no return within {h['timeout_s']:g} s)")
    lines += ["", "## Bad values per variable", "",
              "Every Real parameter and input set to NaN, +inf, -inf, -1, 1e300, 0 and its declared "
              "finite bounds, before initialisation and (inputs, tunable parameters) between steps; "
              "then initialisation and two steps of 0.01 s.", "",
              "| FMU | cases | hangs | crashes | refused | accepted | refusal not naming its cause | "
              "discard naming its condition | declared bound refused | declared bound refused jointly | "
              "declared bound accepted, step discarded | non-finite output after OK | largest call |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for name, b in figures["bad_values"].items():
        lines.append(f"| {name} | {b['cases']:,} | {len(b['hangs'])} | {len(b['crashes'])} | {b['refused']} | "
                     f"{b['accepted']} | {len(b['unnamed_refusals'])} | {b['condition_named']} | "
                     f"{len(b['bounds_refused'])} | {len(b['bounds_refused_joint'])} | "
                     f"{len(b['bounds_step_discarded'])} | "
                     f"{len(b['nonfinite_after_ok'])} | {_fmt_s(b['slowest_s'])} |")
    for name, b in figures["bad_values"].items():
        for h in b["hangs"][:8]:
            c = h["case"] or {}
            lines.append(f"- hang: {name} {c.get('var')} = {c.get('label')} ({c.get('phase')})")
        for kind, rows in (("refusal not naming its cause", b["unnamed_refusals"]),
                           ("declared bound refused", b["bounds_refused"]),
                           ("declared bound accepted, step discarded", b["bounds_step_discarded"])):
            for r in rows[:20]:
                lines.append(f"- {kind}: {name} {r['var']} = {r['label']} ({r['phase']}), {r['status']} at "
                             f"{r['refused_at']}: {_reason(r['message'])}")
    lines += ["", "## Hostile probes", "",
              "A communication step far beyond the models' time scales and start times away from 0; "
              "each must return (any status) within the timeout.", "",
              "| FMU | probe | result |", "|---|---|---|"]
    for p in figures["probes"]:
        lines.append(f"| {p['fmu']} | {p['probe']} | {p['result']} |")
    lines += ["", "## Load/unload cycles", "",
              "Load the library, instantiate, initialise, one step of 0.01 s, terminate, free, dlclose, "
              "in one process after 10 warm-up cycles; resident memory (RSS, /proc/self/statm) and "
              "whether the library is still in /proc/self/maps after each unload.", "",
              "| FMU | cycles | RSS growth | per 1,000 cycles | still mapped after unload | time |",
              "|---|---:|---:|---:|---:|---:|"]
    for c in figures["cycles"]:
        per = c["rss_growth_bytes"] / c["cycles"] * 1000 if c["cycles"] else math.nan
        lines.append(f"| {c['fmu']} | {c['cycles']:,} | {c['rss_growth_bytes'] / 1024:.0f} KiB | "
                     f"{per / 2**20:.2f} MiB | {c['still_mapped']} of {c['cycles']} | {c['seconds']:.0f} s |")
    lines += ["", "## Determinism", "", "Every Real output after every step, compared bit for bit.", ""]
    lines += [f"- {d['what']}: {'bit-identical' if d['same'] else 'DIFFERENT'}" for d in figures["determinism"]]
    lines += ["", "## Reading the figures", "", NOTES]
    return "\n".join(lines) + "\n"


#: The closing section of the report.
NOTES = (
    "A finding's seed reproduces its sequence: `python -m netpocket_sim.reliability_run "
    "'{\"kind\": \"sequences\", \"dir\": \"<extracted FMU>\", \"items\": [SEED]}'` prints its "
    "findings. \"Legal refused\" counts calls the FMU refused as an illegal call sequence in a "
    "state where FMI 2.0 section 4.2.4 allows them; \"hang\" is a call with no return within the "
    "timeout (the worker is then killed and the next item runs in a new one). A refusal names its "
    "cause when its message names the variable set, or, for a discarded step (FMI 2.0 section "
    "4.2.2), states the condition it met with its values (\"discard naming its condition\"). "
    "\"Declared bound refused jointly\" counts the refusals of a value at its min or max, with the "
    "other variables at their starts, that a constraint between variables explains: the "
    "description of the variable or of the one the message names states it (\"jointly ...\"); "
    "\"declared bound refused\" counts the others, which FMI 2.0 section 2.2.7 (inclusive bounds) "
    "does not allow (refused at fmi2SetReal or at initialisation); \"declared bound accepted, step "
    "discarded\" counts values at a bound that were accepted and from which a step of 0.01 s was "
    "then discarded (fmi2Discard, FMI 2.0 section 4.2.2), listed with their reasons. "
    "tests/test_fmi_reliability.py, the short version of this suite, accepts only joint ones."
)


if __name__ == "__main__":
    worker(json.loads(sys.argv[1]))
