#!/usr/bin/env python
"""fswlog benchmark harness.

    .venv/bin/python benchmarks/run.py              # full: 100 k, 1 M, 3.6 M samples
    .venv/bin/python benchmarks/run.py --quick      # smoke: 100 k and 1 M only
    .venv/bin/python benchmarks/run.py --out BENCHMARKS.md --json benchmarks/results.json

Measures, through the public library and the installed ``fswlog`` entry point only:

1. replay kernel (``fswlog.engine.run``): twin + observer and twin + observer + L1,
   samples/s, and the ratio to ``engine="reference"`` timed on the 100 k log;
2. MCAP write (``fswlog.dataset.write_mcap`` → ``fswlog.mcap.Writer.write_columns``) and read
   (``fswlog.mcap.read`` into numpy; also ``dataset.read_mcap``) of the /weld channel
   (8 float64 fields per sample), the ratio to a plain mcap-library loop timed on 100 k
   rows, and ``rerun mcap check`` of every file written;
3. end to end ``fswlog ingest`` → ``fswlog replay`` → ``fswlog report rmspe`` of generated
   CSV logs (the 3.6 M one is a 1-hour log at 1 kHz) under ``/usr/bin/time -v``: wall
   time and peak RSS per command;
4. ``fswlog report rmspe sample_logs`` and ``fswlog --help`` wall time;
5. the numba cache: first-call time of the kernel in two fresh processes sharing a fresh
   ``NUMBA_CACHE_DIR`` (the second must compile nothing), and the same with the CLI;
6. a profile (cProfile + an RSS/stack sampler, ``benchmarks/profile_cli.py``) of each
   end-to-end command on the largest log, for the diagnosis;
7. at scale (``--only scale`` runs it alone and rewrites only its BENCHMARKS.md section,
   between ``<!-- scale:begin -->`` and ``<!-- scale:end -->``): every command on the
   1 M and the largest log with its comparator measured in the same run — the pandas
   parse of the same CSV, ``cp`` of replay's input and output — bytes per sample, peak
   RSS per size (flat memory), ``view --save`` with the defaults, a one-weld campaign.
   ``benchmarks/layout.py`` measures the MCAP layout options of a replayed file.

Writes the raw results as JSON and a Markdown report (machine, command, a table of every
figure with its target and met/missed, the profiles). A hand-written block between
``<!-- analysis:begin -->`` and ``<!-- analysis:end -->`` in an existing report is kept.
Temporary files live in a ``tempfile.TemporaryDirectory``. Generated data is seeded.
No section aborts the run: a failure is recorded and reported, the rest still runs.
"""

from __future__ import annotations

import argparse
import datetime
import gc
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

import gen  # noqa: E402

BIN = Path(sys.executable).parent
FSWLOG = BIN / "fswlog"
RERUN = BIN / "rerun"
GNU_TIME = "/usr/bin/time"
SAMPLE_LOGS = REPO / "sample_logs"

FULL_SIZES = (100_000, 1_000_000, 3_600_000)
QUICK_SIZES = (100_000, 1_000_000)
REF_ROWS = 100_000  # the reference engine and the plain mcap loops run on this many rows
HELP_RUNS = 10
SAMPLE_LOG_RUNS = 3

TARGETS = {
    "twin": 20e6,  # samples/s per core
    "twin_l1": 10e6,
    "mcap_read": 5e6,
    "mcap_write": 2e6,
    "e2e_wall_s": 10.0,
    "e2e_rss_bytes": 1 << 30,
    "sample_logs_s": 3.0,
    "help_s": 0.3,
}

_T0 = time.perf_counter()


def progress(msg: str) -> None:
    print(f"[{time.perf_counter() - _T0:7.1f} s] {msg}", file=sys.stderr, flush=True)


# --- helpers --------------------------------------------------------------------------


class Times(list):
    """Wall times of repeated calls, with CPU time and rusage deltas per call."""

    cpus: list[float]
    rusage: list[dict[str, float]]


def _rusage() -> Any:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF)


def repeat(fn: Callable[[], Any], reps: int) -> tuple[Times, list[float]]:
    """Wall and CPU (process) times of *reps* calls of *fn*; ``walls.rusage`` holds the
    user/system time and minor page faults of each call."""
    walls, cpus = Times(), []
    walls.rusage = []
    for _ in range(reps):
        gc.collect()
        r0 = _rusage()
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        r1 = _rusage()
        walls.rusage.append({"user_s": r1.ru_utime - r0.ru_utime,
                             "sys_s": r1.ru_stime - r0.ru_stime,
                             "minor_faults": r1.ru_minflt - r0.ru_minflt})
        del out
    return walls, cpus


def timing_doc(n: int, walls: list[float], cpus: list[float] | None = None) -> dict[str, Any]:
    best = min(walls)
    i = walls.index(best)
    doc = {"n": n, "reps": len(walls), "wall_s": list(walls), "best_s": best,
           "median_s": statistics.median(walls), "rate_best": n / best,
           "rate_median": n / statistics.median(walls)}
    if cpus:
        doc["cpu_s"] = cpus
        doc["cpu_per_wall_best"] = cpus[i] / best if best > 0 else None
    ru = getattr(walls, "rusage", None)
    if ru:
        doc["rusage"] = ru
        doc["best_user_s"], doc["best_sys_s"] = ru[i]["user_s"], ru[i]["sys_s"]
        doc["best_minor_faults"] = ru[i]["minor_faults"]
    return doc


def _tail(text: str, n: int = 1500) -> str:
    return text if len(text) <= n else "…" + text[-n:]


_TIME_KEYS = {
    "Elapsed (wall clock) time (h:mm:ss or m:ss)": "elapsed",
    "Maximum resident set size (kbytes)": "max_rss_kb",
    "User time (seconds)": "user_s",
    "System time (seconds)": "sys_s",
    "Percent of CPU this job got": "cpu_pct",
    "Minor (reclaiming a frame) page faults": "minor_faults",
    "Major (requiring I/O) page faults": "major_faults",
    "Exit status": "exit_status",
}


def _parse_elapsed(text: str) -> float:
    parts = [float(p) for p in text.strip().split(":")]
    s = 0.0
    for p in parts:
        s = s * 60.0 + p
    return s


def run_timed(cmd: list[str | os.PathLike[str]], *, env: dict[str, str] | None = None,
              cwd: str | os.PathLike[str] | None = None, timeout: float = 900.0,
              workdir: Path | None = None) -> dict[str, Any]:
    """Run *cmd* under ``/usr/bin/time -v``; wall time, peak RSS, CPU, faults, output."""
    cmd = [str(c) for c in cmd]
    doc: dict[str, Any] = {"cmd": shlex.join(cmd)}
    tfile = None
    if os.path.exists(GNU_TIME):
        fd, tfile = tempfile.mkstemp(prefix="gnutime-", suffix=".txt",
                                     dir=str(workdir) if workdir else None)
        os.close(fd)
        full = [GNU_TIME, "-v", "-o", tfile, *cmd]
    else:
        full = cmd
    t0 = time.perf_counter()
    try:
        if tfile:
            p = subprocess.run(full, capture_output=True, text=True, env=env, cwd=cwd,
                               timeout=timeout)
            doc["returncode"] = p.returncode
            out, err = p.stdout, p.stderr
        else:  # no GNU time: rusage of the child via wait4 (no timeout)
            import threading

            proc = subprocess.Popen(full, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True, env=env, cwd=cwd)
            bufs: dict[str, str] = {}
            readers = [threading.Thread(target=lambda k=k, s=s: bufs.__setitem__(k, s.read()))
                       for k, s in (("out", proc.stdout), ("err", proc.stderr))]
            for th in readers:
                th.start()
            _pid, status, ru = os.wait4(proc.pid, 0)
            for th in readers:
                th.join()
            proc.returncode = os.waitstatus_to_exitcode(status)
            doc.update(returncode=proc.returncode, max_rss_kb=ru.ru_maxrss,
                       user_s=ru.ru_utime, sys_s=ru.ru_stime, minor_faults=ru.ru_minflt)
            out, err = bufs.get("out", ""), bufs.get("err", "")
    except subprocess.TimeoutExpired as e:
        doc.update(returncode=None, error=f"timeout after {timeout} s")
        out = (e.stdout or b"").decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        err = (e.stderr or b"").decode() if isinstance(e.stderr, bytes) else (e.stderr or "")
    doc["wall_s"] = time.perf_counter() - t0
    doc["stdout_tail"] = _tail(out or "")
    doc["stderr_tail"] = _tail(err or "")
    doc["_stdout"] = out or ""
    if tfile:
        try:
            for line in Path(tfile).read_text().splitlines():
                key, _, val = line.strip().rpartition(": ")
                if key in _TIME_KEYS:
                    name = _TIME_KEYS[key]
                    val = val.strip()
                    if name == "elapsed":
                        doc["elapsed_s"] = _parse_elapsed(val)
                    elif name == "cpu_pct":
                        doc[name] = float(val.rstrip("%")) if val.rstrip("%") else None
                    elif name in ("user_s", "sys_s"):
                        doc[name] = float(val)
                    else:
                        doc[name] = int(val)
        finally:
            os.unlink(tfile)
    doc["ok"] = doc.get("returncode") == 0
    return doc


def public(doc: dict[str, Any]) -> dict[str, Any]:
    """*doc* without the private (full output) keys, for the JSON file."""
    return {k: v for k, v in doc.items() if not k.startswith("_")}


def rerun_check(path: Path) -> dict[str, Any]:
    """``rerun mcap check FILE``: exit code and per-topic status."""
    if not RERUN.exists():
        return {"ok": None, "error": f"{RERUN} not found"}
    t0 = time.perf_counter()
    p = subprocess.run([str(RERUN), "mcap", "check", str(path)], capture_output=True,
                       text=True, timeout=600)
    statuses = []
    in_table = False
    for line in p.stdout.splitlines():
        if line.startswith("───") or line.startswith("---"):
            in_table = True
            continue
        if in_table and line.strip():
            statuses.append(line.split()[0])
    return {"ok": p.returncode == 0 and bool(statuses) and all(s == "ok" for s in statuses),
            "returncode": p.returncode, "topic_status": statuses,
            "seconds": time.perf_counter() - t0, "stdout_tail": _tail(p.stdout, 800),
            "stderr_tail": _tail(p.stderr, 800)}


def versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for pkg in ("fswlog", "numpy", "numba", "llvmlite", "mcap", "protobuf", "zstandard",
                "pyarrow", "scipy", "pandas", "rerun-sdk", "click"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def machine() -> dict[str, Any]:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                mem = int(line.split()[1]) * 1024
    except OSError:
        pass
    git: dict[str, Any] = {}
    try:
        git["commit"] = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"],
                                       capture_output=True, text=True, timeout=10).stdout.strip()
        st = subprocess.run(["git", "--no-optional-locks", "-C", str(REPO), "status",
                             "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True, timeout=10).stdout
        git["modified"] = [ln[3:] for ln in st.splitlines() if ln.strip()]
    except (OSError, subprocess.SubprocessError):
        pass
    return {
        "cpu": cpu, "logical_cpus": os.cpu_count(),
        "usable_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "ram_bytes": mem, "python": sys.version.split()[0],
        "python_full": sys.version, "platform": platform.platform(),
        "executable": sys.executable, "versions": versions(), "git": git,
    }


def _cpu_jiffies() -> float | None:
    """Busy CPU time of the whole machine so far [s] (from /proc/stat)."""
    try:
        with open("/proc/stat") as f:
            parts = f.readline().split()[1:]
        v = [int(x) for x in parts]
        busy = v[0] + v[1] + v[2] + v[5] + v[6] + (v[7] if len(v) > 7 else 0)
        return busy / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _own_cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


class ForeignLoad:
    """CPU used by *other* processes during a section, in cores (machine busy time minus
    this harness and its children, over the wall time)."""

    def __enter__(self) -> ForeignLoad:
        self.m0, self.o0, self.t0 = _cpu_jiffies(), _own_cpu(), time.perf_counter()
        return self

    def __exit__(self, *exc: Any) -> None:
        m1, o1, t1 = _cpu_jiffies(), _own_cpu(), time.perf_counter()
        self.cores = None
        if self.m0 is not None and m1 is not None and t1 > self.t0:
            self.cores = max(0.0, ((m1 - self.m0) - (o1 - self.o0)) / (t1 - self.t0))


def loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


# --- generated data -------------------------------------------------------------------


class Data:
    """Generated logs, made once per size."""

    def __init__(self) -> None:
        self._cols: dict[int, dict[str, np.ndarray]] = {}
        self.gen_s: dict[int, float] = {}

    def cols(self, n: int) -> dict[str, np.ndarray]:
        if n not in self._cols:
            t0 = time.perf_counter()
            self._cols[n] = gen.make_log(n)
            self.gen_s[n] = time.perf_counter() - t0
        return self._cols[n]


def experiment(tmp: Path):
    from fswlog import params

    p = tmp / "bench_experiment.toml"
    p.write_text(gen.experiment_toml(0), encoding="utf-8")
    return params.load(str(p))


# --- 1. replay kernel ---------------------------------------------------------------------


def _inputs(c: dict[str, np.ndarray], controller: bool):
    from fswlog import engine

    if not controller:
        return engine.ReplayInputs(c["spindle_torque_nm"], c["spindle_speed_rpm"],
                                   c["axial_force_n"])
    return engine.ReplayInputs(c["spindle_torque_nm"], c["spindle_speed_rpm"],
                               c["axial_force_n"],
                               spindle_speed_set_rpm=c["spindle_speed_set_rpm"],
                               controller_active=c["controller_active"],
                               temperature_set_c=c["temperature_set_c"])


BLOCK_ROWS = 65536  # the block size of the streaming replay (fswlog.replay.STREAM_BLOCK_ROWS)


def _slice_inputs(inp: Any, a: int, b: int) -> Any:
    import dataclasses

    from fswlog import engine

    kw = {f.name: (None if getattr(inp, f.name) is None else getattr(inp, f.name)[a:b])
          for f in dataclasses.fields(inp)}
    return engine.ReplayInputs(**kw)


def bench_kernel(sizes: tuple[int, ...], data: Data, tmp: Path) -> dict[str, Any]:
    from fswlog import engine

    exp = experiment(tmp)
    T_s = gen.SAMPLE_PERIOD_S
    res: dict[str, Any] = {"sample_period_s": T_s, "compiled": {}, "reference": {}}
    small = _inputs(data.cols(sizes[0]), True)
    t0 = time.perf_counter()
    engine.run(small, exp, T_s, controller=True)  # kernel import + cache load / compile
    res["in_process_first_call_s"] = time.perf_counter() - t0
    for n in sizes:
        c = data.cols(n)
        reps = 15 if n <= 200_000 else 7 if n <= 1_500_000 else 5
        for mode, ctl in (("twin", False), ("twin_l1", True)):
            inp = _inputs(c, ctl)
            walls, cpus = repeat(lambda: engine.run(inp, exp, T_s, controller=ctl), reps)
            doc = timing_doc(n, walls, cpus)
            r = engine.run(inp, exp, T_s, controller=ctl)
            o = r.outputs
            doc["saturated_fraction"] = float(np.mean(o["observer_saturated"]))
            doc["ill_conditioned_fraction"] = float(np.mean(o["soft_sensor_ill_conditioned"]))
            doc["skipped_steps"] = r.skipped_steps
            del r, o
            # as `fswlog replay` runs it: blocks of 64 k rows with the state carried, so the
            # outputs are small reused buffers instead of fresh multi-100 MB arrays
            if n > BLOCK_ROWS:
                blocks = [_slice_inputs(inp, a, min(n, a + BLOCK_ROWS))
                          for a in range(0, n, BLOCK_ROWS)]

                def blockwise(blocks=blocks, ctl=ctl) -> None:
                    state = None
                    for b in blocks:
                        state = engine.run(b, exp, T_s, controller=ctl, state=state).state

                bw, bc = repeat(blockwise, reps)
                doc["blockwise"] = timing_doc(n, bw, bc)
            res["compiled"].setdefault(mode, {})[str(n)] = doc
            progress(f"kernel {mode:8s} n={n:>9,}: {doc['rate_best'] / 1e6:7.2f} M samples/s "
                     f"(best of {reps}; median {doc['rate_median'] / 1e6:.2f})"
                     + (f"; in 64 k blocks {doc['blockwise']['rate_best'] / 1e6:.2f} M/s"
                        if "blockwise" in doc else ""))
    # reference path on the REF_ROWS log (a whole generated weld of that length), once
    c = data.cols(REF_ROWS)
    for mode, ctl in (("twin", False), ("twin_l1", True)):
        inp = _inputs(c, ctl)
        box: list[Any] = []
        walls, cpus = repeat(lambda: box.append(
            engine.run(inp, exp, T_s, controller=ctl, engine="reference").outputs), 1)
        doc = timing_doc(REF_ROWS, walls, cpus)
        a = box.pop()
        b = engine.run(inp, exp, T_s, controller=ctl).outputs
        doc["bit_identical_to_compiled"] = bool(
            a.keys() == b.keys() and all(np.array_equal(a[k].view(np.int64), b[k].view(np.int64))
                                         for k in a))
        res["reference"][mode] = doc
        progress(f"reference {mode:8s} n={REF_ROWS:,}: {doc['rate_best'] / 1e3:.1f} k samples/s; "
                 f"bit-identical to compiled: {doc['bit_identical_to_compiled']}")
        del a, b
    for mode in ("twin", "twin_l1"):
        ref_rate = res["reference"][mode]["rate_best"]
        for doc in res["compiled"][mode].values():
            doc["ratio_to_reference"] = doc["rate_best"] / ref_rate
    return res


# --- 2. MCAP write / read ---------------------------------------------------------------


def _weld_log(c: dict[str, np.ndarray]):
    from fswlog import dataset

    return dataset.WeldLog(time_s=c["time_s"],
                           signals={k: c[k] for k in gen.WELD_FIELDS[1:]})


def _fswlog_write(log, path: Path) -> None:
    from fswlog import dataset

    with open(path, "wb") as f:
        dataset.write_mcap(log, f)


def _plain_write(c: dict[str, np.ndarray], n: int, path: Path) -> None:
    """The plain mcap-library loop: one protobuf message per row, add_message each."""
    from mcap.writer import Writer

    from fswlog import schema

    cls = schema.message_class(schema.WELD)
    names = gen.WELD_FIELDS
    cols = [c[k][:n].tolist() for k in names]
    lt = np.round(c["time_s"][:n] * 1e9).astype(np.uint64).tolist()
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="plain mcap loop")
        sid = w.register_schema(name=schema.WELD, encoding="protobuf",
                                data=schema.file_descriptor_set())
        cid = w.register_channel(topic="/weld", message_encoding="protobuf", schema_id=sid)
        for i, (t, row) in enumerate(zip(lt, zip(*cols, strict=True), strict=True)):
            msg = cls(**dict(zip(names, row, strict=True)))
            w.add_message(cid, log_time=t, data=msg.SerializeToString(), publish_time=t,
                          sequence=i)
        w.finish()


def _plain_read(path: Path) -> dict[str, np.ndarray]:
    """The plain mcap-library loop: iter_messages + protobuf decode into numpy."""
    from mcap.reader import make_reader

    from fswlog import schema

    cls = schema.message_class(schema.WELD)
    names = gen.WELD_FIELDS
    lists: dict[str, list[float]] = {k: [] for k in names}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic != "/weld":
                continue
            m = cls.FromString(message.data)
            for k in names:
                lists[k].append(getattr(m, k))
    return {k: np.array(v, dtype=np.float64) for k, v in lists.items()}


def bench_mcap(sizes: tuple[int, ...], data: Data, tmp: Path) -> dict[str, Any]:
    from fswlog import dataset, mcap

    res: dict[str, Any] = {"fields": list(gen.WELD_FIELDS), "fswlog": {}, "plain": {}}
    for n in sizes:
        c = data.cols(n)
        log = _weld_log(c)
        path = tmp / f"mcap_bench_{n}.mcap"
        reps = 7 if n <= 200_000 else 5 if n <= 1_500_000 else 3
        doc: dict[str, Any] = {"n": n}
        walls, cpus = repeat(lambda: _fswlog_write(log, path), reps)
        doc["write"] = timing_doc(n, walls, cpus)
        doc["file_bytes"] = path.stat().st_size
        doc["bytes_per_sample"] = doc["file_bytes"] / n
        walls, cpus = repeat(lambda: mcap.read(str(path)), reps)
        doc["read"] = timing_doc(n, walls, cpus)
        got = mcap.read(str(path)).columns.get("/weld", {})
        doc["roundtrip_exact"] = all(k in got and np.array_equal(got[k], c[k])
                                     for k in gen.WELD_FIELDS)
        del got
        walls, cpus = repeat(lambda: dataset.read_mcap(str(path)), reps)
        doc["read_weldlog"] = timing_doc(n, walls, cpus)
        doc["rerun_check"] = rerun_check(path)
        res["fswlog"][str(n)] = doc
        progress(f"mcap n={n:>9,}: write {doc['write']['rate_best'] / 1e6:6.2f} M/s, read "
                 f"{doc['read']['rate_best'] / 1e6:6.2f} M/s (read_mcap "
                 f"{doc['read_weldlog']['rate_best'] / 1e6:.2f}), {doc['bytes_per_sample']:.1f} "
                 f"B/sample, rerun check ok: {doc['rerun_check'].get('ok')}, exact: "
                 f"{doc['roundtrip_exact']}")
        if n == REF_ROWS or (n == sizes[0] and REF_ROWS not in sizes):
            m = min(n, REF_ROWS)
            ppath = tmp / f"mcap_plain_{m}.mcap"
            walls, _ = repeat(lambda: _plain_write(c, m, ppath), 1)
            res["plain"]["write"] = timing_doc(m, walls)
            res["plain"]["write"]["file_bytes"] = ppath.stat().st_size
            res["plain"]["write_rerun_check"] = rerun_check(ppath)
            walls, _ = repeat(lambda: _plain_read(path), 1)  # the file fswlog wrote
            res["plain"]["read"] = timing_doc(n, walls)
            back = _plain_read(path)
            res["plain"]["read_matches_fswlog"] = all(np.array_equal(back[k], c[k])
                                                      for k in gen.WELD_FIELDS)
            ppath.unlink()
            progress(f"plain mcap loop n={m:,}: write {res['plain']['write']['rate_best'] / 1e6:.3f}"
                     f" M/s, read {res['plain']['read']['rate_best'] / 1e6:.3f} M/s")
        path.unlink()
    for n, doc in res["fswlog"].items():
        for kind in ("write", "read"):
            p = res["plain"].get(kind)
            if p:
                doc[kind]["ratio_to_plain"] = doc[kind]["rate_best"] / p["rate_best"]
                doc[kind]["plain_extrapolated"] = int(n) != p["n"]
    return res


# --- 3. end to end ------------------------------------------------------------------------


def _count_cache_lines(text: str) -> dict[str, int]:
    return {"saved": sum(1 for ln in text.splitlines()
                         if ln.startswith("[cache] data saved")),
            "loaded": sum(1 for ln in text.splitlines()
                          if ln.startswith("[cache] data loaded"))}


def bench_e2e(sizes: tuple[int, ...], data: Data, tmp: Path, *,
              profile: bool) -> tuple[dict[str, Any], dict[str, Any]]:
    res: dict[str, Any] = {}
    prof: dict[str, Any] = {}
    biggest = max(sizes)
    for n in sizes:
        d = tmp / f"e2e_{n}"
        d.mkdir()
        t0 = time.perf_counter()
        csv_path, _toml = gen.write_weld_files(n, d, cols=data.cols(n))
        doc: dict[str, Any] = {"n": n, "duration_s": n * gen.SAMPLE_PERIOD_S,
                               "csv_write_s": time.perf_counter() - t0,
                               "csv_bytes": csv_path.stat().st_size, "runs": []}
        mcap_path = d / f"bench_{n}.mcap"
        rep_path = d / f"bench_{n}.replay.mcap"
        reps = 3 if n <= 200_000 else 2
        env_replay = dict(os.environ, NUMBA_DEBUG_CACHE="1")
        for r in range(reps):
            run: dict[str, Any] = {}
            for name, cmd, env in (
                    ("ingest", [FSWLOG, "ingest", csv_path, "-o", mcap_path, "--force"], None),
                    ("replay", [FSWLOG, "replay", mcap_path, "-o", rep_path, "--force"],
                     env_replay),
                    ("report", [FSWLOG, "report", "rmspe", rep_path], None)):
                out = run_timed(cmd, env=env, cwd=d, workdir=tmp)
                if name == "replay":
                    out["numba_cache"] = _count_cache_lines(out["_stdout"])
                run[name] = public(out)
                if not out["ok"]:
                    progress(f"  {name} FAILED (exit {out.get('returncode')}): "
                             f"{out['stderr_tail'][-300:]}")
            run["total_s"] = sum(run[k].get("elapsed_s", run[k]["wall_s"])
                                 for k in ("ingest", "replay", "report"))
            run["ok"] = all(run[k]["ok"] for k in ("ingest", "replay", "report"))
            doc["runs"].append(run)
            progress(f"e2e n={n:>9,} run {r + 1}/{reps}: " + ", ".join(
                f"{k} {run[k].get('elapsed_s', run[k]['wall_s']):.2f} s / "
                f"{run[k].get('max_rss_kb', 0) / 1024:.0f} MiB"
                for k in ("ingest", "replay", "report")) + f"; total {run['total_s']:.2f} s")
        doc["mcap_bytes"] = mcap_path.stat().st_size if mcap_path.exists() else None
        doc["replay_mcap_bytes"] = rep_path.stat().st_size if rep_path.exists() else None
        ok_runs = [r for r in doc["runs"] if r["ok"]] or doc["runs"]
        best = min(ok_runs, key=lambda r: r["total_s"])
        doc["best_total_s"] = best["total_s"]
        doc["ok"] = all(r["ok"] for r in doc["runs"])
        doc["commands"] = {}
        for k in ("ingest", "replay", "report"):
            walls = [r[k].get("elapsed_s", r[k]["wall_s"]) for r in ok_runs]
            doc["commands"][k] = {
                "best_s": min(walls), "median_s": statistics.median(walls),
                "max_rss_bytes": max(r[k].get("max_rss_kb", 0) for r in ok_runs) * 1024,
                "user_s": best[k].get("user_s"), "sys_s": best[k].get("sys_s"),
                "minor_faults": best[k].get("minor_faults"), "cpu_pct": best[k].get("cpu_pct"),
            }
        doc["peak_rss_bytes"] = max(c["max_rss_bytes"] for c in doc["commands"].values())
        doc["report_stdout"] = best["report"].get("stdout_tail", "")
        if n == biggest:
            doc["rerun_check_ingest"] = rerun_check(mcap_path) if mcap_path.exists() else None
            doc["rerun_check_replay"] = rerun_check(rep_path) if rep_path.exists() else None
            progress("rerun mcap check of the e2e files: ingest "
                     f"{(doc['rerun_check_ingest'] or {}).get('ok')}, replay "
                     f"{(doc['rerun_check_replay'] or {}).get('ok')}")
            if profile:
                prof = profile_commands(d, csv_path, tmp)
        res[str(n)] = doc
        for p in d.iterdir():
            p.unlink()
        d.rmdir()
    return res, prof


def profile_commands(d: Path, csv_path: Path, tmp: Path) -> dict[str, Any]:
    """cProfile + RSS sampler of each e2e command (and of report rmspe sample_logs)."""
    out: dict[str, Any] = {}
    pm, pr = d / "profile.mcap", d / "profile.replay.mcap"
    jobs = [
        ("ingest", ["ingest", str(csv_path), "-o", str(pm), "--force"]),
        ("replay", ["replay", str(pm), "-o", str(pr), "--force"]),
        ("report", ["report", "rmspe", str(pr)]),
        ("report_sample_logs", ["report", "rmspe", str(SAMPLE_LOGS)]),
    ]
    for name, args in jobs:
        jpath = tmp / f"profile_{name}.json"
        cmd = [sys.executable, str(HERE / "profile_cli.py"), str(jpath), "--", *args]
        r = run_timed(cmd, cwd=d, workdir=tmp)
        doc: dict[str, Any] = {"cmd": r["cmd"], "ok": r["ok"], "wall_s": r["wall_s"]}
        if jpath.exists():
            doc.update(json.loads(jpath.read_text()))
            jpath.unlink()
        else:
            doc["error"] = r["stderr_tail"]
        doc["display"] = "fswlog " + shlex.join(args).replace(str(d) + "/", "").replace(
            str(SAMPLE_LOGS), "sample_logs")
        out[name] = doc
        progress(f"profiled {name}: {doc.get('wall_s_under_profile', float('nan')):.2f} s under "
                 f"cProfile, peak RSS {doc.get('ru_maxrss_bytes', 0) / 2**20:.0f} MiB")
    return out


# --- 4. CLI latency -----------------------------------------------------------------------


def bench_cli(tmp: Path) -> dict[str, Any]:
    res: dict[str, Any] = {}
    subprocess.run([str(FSWLOG), "--help"], capture_output=True, timeout=60)  # warm the disk
    walls = []
    rc = []
    for _ in range(HELP_RUNS):
        t0 = time.perf_counter()
        p = subprocess.run([str(FSWLOG), "--help"], capture_output=True, timeout=60)
        walls.append(time.perf_counter() - t0)
        rc.append(p.returncode)
    res["help"] = {"runs": HELP_RUNS, "wall_s": walls, "median_s": statistics.median(walls),
                   "min_s": min(walls), "max_s": max(walls), "ok": all(c == 0 for c in rc)}
    progress(f"fswlog --help: median {res['help']['median_s'] * 1e3:.0f} ms of {HELP_RUNS}")
    runs = []
    for _ in range(SAMPLE_LOG_RUNS):
        r = run_timed([FSWLOG, "report", "rmspe", SAMPLE_LOGS], cwd=tmp, workdir=tmp)
        runs.append(public(r))
    walls = [r.get("elapsed_s", r["wall_s"]) for r in runs]
    res["sample_logs"] = {
        "path": str(SAMPLE_LOGS), "runs": runs, "wall_s": walls,
        "median_s": statistics.median(walls), "min_s": min(walls),
        "max_rss_bytes": max(r.get("max_rss_kb", 0) for r in runs) * 1024,
        "ok": all(r["ok"] for r in runs),
        "n_files": len([p for p in SAMPLE_LOGS.iterdir() if p.name.endswith(".csv.gz")])
        if SAMPLE_LOGS.is_dir() else 0,
    }
    progress(f"report rmspe sample_logs: median {res['sample_logs']['median_s']:.2f} s of "
             f"{SAMPLE_LOG_RUNS} (ok: {res['sample_logs']['ok']})")
    return res


# --- 5. numba cache ---------------------------------------------------------------------


def bench_cache(data: Data, tmp: Path) -> dict[str, Any]:
    res: dict[str, Any] = {"probe": [], "cli": []}
    cache_dir = tmp / "numba_cache_probe"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), NUMBA_DEBUG_CACHE="1")
    for i in range(2):
        jpath = tmp / f"cache_probe_{i}.json"
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, str(HERE / "cache_probe.py"), str(jpath)],
                           capture_output=True, text=True, env=env, timeout=600)
        doc: dict[str, Any] = {"process_wall_s": time.perf_counter() - t0,
                               "returncode": p.returncode,
                               "debug_cache": _count_cache_lines(p.stdout),
                               "debug_cache_lines": [ln for ln in p.stdout.splitlines()
                                                     if ln.startswith("[cache]")][:10]}
        if jpath.exists():
            doc.update(json.loads(jpath.read_text()))
        else:
            doc["error"] = _tail(p.stderr)
        res["probe"].append(doc)
        progress(f"cache probe process {i + 1}: first call {doc.get('first_call_s', float('nan')):.3f}"
                 f" s (+ numba import {doc.get('numba_import_s', float('nan')):.3f} s), hits "
                 f"{doc.get('cache_hits')}, misses {doc.get('cache_misses')}, saved "
                 f"{doc['debug_cache']['saved']}")
    # the same through the CLI: fswlog replay twice with another fresh cache dir
    d = tmp / "cache_cli"
    d.mkdir()
    csv_path, _ = gen.write_weld_files(REF_ROWS, d, cols=data.cols(REF_ROWS))
    mcap_path = d / "c.mcap"
    ing = run_timed([FSWLOG, "ingest", csv_path, "-o", mcap_path], cwd=d, workdir=tmp)
    env2 = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "numba_cache_cli"), NUMBA_DEBUG_CACHE="1")
    for i in range(2):
        r = run_timed([FSWLOG, "replay", mcap_path, "-o", d / "c.replay.mcap", "--force"],
                      env=env2, cwd=d, workdir=tmp)
        r["numba_cache"] = _count_cache_lines(r["_stdout"])
        res["cli"].append(public(r))
        progress(f"cache CLI replay {i + 1} (n={REF_ROWS:,}): {r.get('elapsed_s', r['wall_s']):.2f}"
                 f" s, cache saved {r['numba_cache']['saved']}, loaded {r['numba_cache']['loaded']}"
                 f" (ok: {r['ok']})")
    res["cli_ingest_ok"] = ing["ok"]
    p1, p2 = (res["probe"] + [{}, {}])[:2]
    c2 = res["cli"][1] if len(res["cli"]) > 1 else {}
    res["second_run_compiles_nothing"] = bool(
        p2.get("returncode") == 0 and p2.get("cache_misses") == 0 and p2.get("cache_hits", 0) >= 1
        and p2["debug_cache"]["saved"] == 0 and p1.get("cache_misses", 0) >= 1
        and c2.get("ok") and c2["numba_cache"]["saved"] == 0 and c2["numba_cache"]["loaded"] >= 1)
    for p in d.iterdir():
        p.unlink()
    d.rmdir()
    return res


# --- targets -----------------------------------------------------------------------------


def _fmt_rate(x: float | None) -> str:
    if x is None:
        return "–"
    if x >= 1e6:
        return f"{x / 1e6:.2f} M/s"
    return f"{x / 1e3:.1f} k/s"


def _fmt_n(n: int) -> str:
    return f"{n / 1e6:g} M" if n >= 1_000_000 else f"{n / 1e3:g} k"


def _mib(b: float | None) -> str:
    return "–" if not b else f"{b / 2**20:.0f} MiB"


def _at_least(value: float, target: float) -> tuple[bool, str]:
    if value >= target:
        return True, f"met ({value / target:.2f}× the target)"
    return False, f"missed by {100 * (1 - value / target):.0f} % ({target / value:.2f}× too slow)"


def _below(value: float, target: float, unit: str = "s") -> tuple[bool, str]:
    if value < target:
        return True, f"met ({value / target:.2f}× the limit)"
    over = value - target
    over_s = f"{over:.2f} {unit}" if unit == "s" else f"{over / 2**20:.0f} MiB"
    return False, f"missed: {over_s} over ({value / target:.2f}× the limit)"


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []

    def add(figure: str, value: str, target: str, met: bool | None, note: str) -> None:
        rows.append({"figure": figure, "value": value, "target": target, "met": met,
                     "note": note})

    k = results.get("kernel") or {}
    for mode, label, tkey in (("twin", "replay kernel, twin + observer", "twin"),
                              ("twin_l1", "replay kernel, twin + observer + L1", "twin_l1")):
        for n, doc in (k.get("compiled", {}).get(mode) or {}).items():
            met, note = _at_least(doc["rate_best"], TARGETS[tkey])
            add(f"{label}, {_fmt_n(int(n))} samples", _fmt_rate(doc["rate_best"]),
                f"≥ {TARGETS[tkey] / 1e6:g} M/s per core", met,
                f"{note}; {doc.get('ratio_to_reference', float('nan')):.0f}× the reference path")
            if "blockwise" in doc:
                bw = doc["blockwise"]["rate_best"]
                met_b, note_b = _at_least(bw, TARGETS[tkey])
                add(f"{label}, {_fmt_n(int(n))} samples in 64 k blocks (as `fswlog replay` "
                    "streams)", _fmt_rate(bw), f"≥ {TARGETS[tkey] / 1e6:g} M/s per core",
                    met_b, f"{note_b}; state carried across blocks, same bits")
        ref = k.get("reference", {}).get(mode)
        if ref:
            add(f"{label}, reference path ({_fmt_n(ref['n'])} log)", _fmt_rate(ref["rate_best"]),
                "(baseline)", None,
                f"bit-identical to the compiled kernel: {ref.get('bit_identical_to_compiled')}")
    m = results.get("mcap") or {}
    for kind, tkey, label in (("write", "mcap_write", "MCAP write (dataset.write_mcap)"),
                              ("read", "mcap_read", "MCAP read (fswlog.mcap.read → numpy)")):
        for n, doc in (m.get("fswlog") or {}).items():
            d = doc[kind]
            met, note = _at_least(d["rate_best"], TARGETS[tkey])
            if "ratio_to_plain" in d:
                note += (f"; {d['ratio_to_plain']:.0f}× the plain mcap loop"
                         + (" (plain loop timed on 100 k rows)" if d.get("plain_extrapolated")
                            else ""))
            add(f"{label}, {_fmt_n(int(n))} samples", _fmt_rate(d["rate_best"]),
                f"≥ {TARGETS[tkey] / 1e6:g} M/s", met, note)
    for kind in ("write", "read"):
        p = m.get("plain", {}).get(kind)
        if p:
            add(f"plain mcap loop {kind}, {_fmt_n(p['n'])} rows", _fmt_rate(p["rate_best"]),
                "(baseline)", None, "mcap Writer.add_message + SerializeToString" if kind ==
                "write" else "make_reader(validate_crcs=True).iter_messages + FromString")
    for n, doc in (m.get("fswlog") or {}).items():
        rc = doc.get("rerun_check") or {}
        add(f"`rerun mcap check` of the {_fmt_n(int(n))} MCAP bench file",
            "pass" if rc.get("ok") else "FAIL", "pass", bool(rc.get("ok")),
            f"exit {rc.get('returncode')}, topics {rc.get('topic_status')}")
    e = results.get("e2e") or {}
    if e:
        big = max(e, key=int)
        doc = e[big]
        hour = int(big) >= 3_600_000
        what = "1-hour log (3.6 M samples)" if hour else f"{_fmt_n(int(big))}-sample log"
        met, note = _below(doc["best_total_s"], TARGETS["e2e_wall_s"])
        cmds = doc["commands"]
        parts = ", ".join(f"{c} {cmds[c]['best_s']:.2f} s" for c in cmds)
        add(f"end to end ingest → replay → report rmspe, {what}",
            f"{doc['best_total_s']:.2f} s", "< 10 s", met if doc["ok"] else False,
            f"{note}; {parts}" + ("" if doc["ok"] else "; A COMMAND FAILED"))
        met, note = _below(doc["peak_rss_bytes"], TARGETS["e2e_rss_bytes"], unit="B")
        parts = ", ".join(f"{c} {_mib(cmds[c]['max_rss_bytes'])}" for c in cmds)
        add(f"end to end peak RSS (largest command), {what}", _mib(doc["peak_rss_bytes"]),
            "< 1 GiB", met, f"{note}; {parts}")
        for c in cmds:
            add(f"  `fswlog {c if c != 'report' else 'report rmspe'}`, {what}",
                f"{cmds[c]['best_s']:.2f} s, {_mib(cmds[c]['max_rss_bytes'])}", "(part)", None,
                f"user {cmds[c]['user_s']} s, sys {cmds[c]['sys_s']} s, "
                f"{cmds[c]['minor_faults']} minor faults")
        if "1000000" in e and big != "1000000":
            a, b = e["1000000"], e[big]
            ratio = b["peak_rss_bytes"] / a["peak_rss_bytes"]
            per_m = (b["peak_rss_bytes"] - a["peak_rss_bytes"]) / ((int(big) - 1e6) / 1e6)
            add(f"peak RSS 1 M vs {_fmt_n(int(big))} samples (largest command)",
                f"{_mib(a['peak_rss_bytes'])} → {_mib(b['peak_rss_bytes'])}",
                "(does memory grow?)", None,
                (f"grows: {ratio:.2f}× for {int(big) / 1e6:.1f}× the samples, ≈ "
                 f"{per_m / 2**20:.0f} MiB per M samples" if ratio >= 1.25 else
                 f"flat: {ratio:.2f}× for {int(big) / 1e6:.1f}× the samples") + "; per command: "
                + ", ".join(f"{c} {_mib(a['commands'][c]['max_rss_bytes'])} → "
                            f"{_mib(b['commands'][c]['max_rss_bytes'])}" for c in b["commands"]))
        ri, rr = doc.get("rerun_check_ingest"), doc.get("rerun_check_replay")
        if ri or rr:
            ok = bool((ri or {}).get("ok")) and bool((rr or {}).get("ok"))
            add(f"`rerun mcap check` of the e2e ingest and replay files, {what}",
                "pass" if ok else "FAIL", "pass", ok,
                f"ingest: {(ri or {}).get('topic_status')}, replay: {(rr or {}).get('topic_status')}")
    cli = results.get("cli") or {}
    if "sample_logs" in cli:
        s = cli["sample_logs"]
        met, note = _below(s["median_s"], TARGETS["sample_logs_s"])
        add(f"`fswlog report rmspe sample_logs` ({s['n_files']} logs)", f"{s['median_s']:.2f} s",
            "< 3 s", met if s["ok"] else False,
            f"{note}; median of {len(s['wall_s'])}, peak RSS {_mib(s['max_rss_bytes'])}")
    if "help" in cli:
        h = cli["help"]
        met, note = _below(h["median_s"], TARGETS["help_s"])
        add("`fswlog --help`", f"{h['median_s'] * 1e3:.0f} ms", "< 0.3 s", met,
            f"{note}; median of {h['runs']} (min {h['min_s'] * 1e3:.0f}, max "
            f"{h['max_s'] * 1e3:.0f} ms)")
    c = results.get("cache") or {}
    if c:
        p = c.get("probe") or []
        cl = c.get("cli") or []
        v = c.get("second_run_compiles_nothing")
        detail = ""
        if len(p) == 2 and "first_call_s" in p[0] and "first_call_s" in p[1]:
            detail = (f"first engine.run in a fresh process: {p[0]['first_call_s']:.2f} s cold "
                      f"(compiles, misses {p[0]['cache_misses']}) → {p[1]['first_call_s']:.2f} s "
                      f"(cache hits {p[1]['cache_hits']}, misses {p[1]['cache_misses']}, "
                      f"'data saved' lines {p[1]['debug_cache']['saved']}), + numba import "
                      f"{p[1]['numba_import_s']:.2f} s")
        if len(cl) == 2:
            detail += (f"; `fswlog replay` 100 k: {cl[0].get('elapsed_s', 0):.2f} s → "
                       f"{cl[1].get('elapsed_s', 0):.2f} s (saved {cl[1]['numba_cache']['saved']}, "
                       f"loaded {cl[1]['numba_cache']['loaded']})")
        add("second run compiles nothing (numba cache)", "yes" if v else "NO", "yes", bool(v),
            detail)
    return rows


# --- report ------------------------------------------------------------------------------

ANALYSIS_BEGIN = "<!-- analysis:begin -->"
ANALYSIS_END = "<!-- analysis:end -->"
#: The section benchmarks/parallel.py writes; kept as it is.
PARALLEL_BEGIN, PARALLEL_END = "<!-- parallel:begin -->", "<!-- parallel:end -->"

README_PARAGRAPH = """\
`benchmarks/run.py` measures fswlog on generated, seeded logs of 100 k, 1 M and 3.6 M
samples (the last is a 1-hour weld at 1 kHz): the compiled replay kernel (twin + observer,
and with the L1 controller) against the plain reference path, MCAP write and read against
a plain mcap-library loop, `fswlog ingest` → `replay` → `report rmspe` end to end with
wall time and peak RSS per command (`/usr/bin/time -v`), `report rmspe sample_logs`,
`fswlog --help`, and that a second process compiles nothing (numba cache). Run
`.venv/bin/python benchmarks/run.py` (about 2 minutes on 2 cores; `--quick` stops at
1 M samples and writes `benchmarks/BENCHMARKS.quick.md` instead); it writes this file and
the raw figures to `benchmarks/results.json`. Timings are best of several runs on a
shared machine; the profile section says where the time and memory go."""


def _met(m: bool | None) -> str:
    return "–" if m is None else ("met" if m else "**missed**")


def _md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return out


def _profile_md(name: str, doc: dict[str, Any]) -> list[str]:
    lines = [f"#### `{doc.get('display', name)}`", ""]
    if "cprofile" not in doc:
        return lines + [f"profile failed: {doc.get('error', '?')}", ""]
    cp = doc["cprofile"]
    F = cp["functions"]
    lines.append(f"{doc['wall_s_under_profile']:.2f} s under cProfile (exit "
                 f"{doc['exit_code']}); peak RSS {_mib(doc['ru_maxrss_bytes'])}, reached at "
                 f"{doc['sampled_peak_t_s']:.2f} s in "
                 f"`{' ← '.join(doc['peak_stack'][:4]) or '?'}`.")
    if doc.get("children_maxrss_bytes"):
        lines.append(f"The command ran work in child processes (largest: "
                     f"{_mib(doc['children_maxrss_bytes'])}); they are not profiled, the main "
                     "process's time shows as waiting.")
    lines.append("")
    rows = []
    for f in cp["by_cumtime_fswlog"][:14]:
        r = F[f]
        rows.append([f"`{f}`", f"{r['cumtime']:.3f}", f"{r['tottime']:.3f}", str(r["ncalls"])])
    lines += _md_table(["fswlog function (cumulative)", "cum s", "own s", "calls"], rows)
    lines.append("")
    rows = []
    for f in cp["by_tottime"][:12]:
        r = F[f]
        callers = sorted(r["callers"].items(), key=lambda kv: -kv[1]["tottime"])[:2]
        cs = "; ".join(f"{c} {v['tottime']:.3f}" for c, v in callers)
        rows.append([f"`{f}`", f"{r['tottime']:.3f}", str(r["ncalls"]), cs])
    lines += _md_table(["own time (incl. C calls)", "own s", "calls", "main callers (s)"], rows)
    lines.append("")
    samp = doc.get("samples_by_fswlog_function") or []
    if samp:
        per = doc["wall_s_under_profile"] / max(1, doc["n_samples"])
        lines.append("Sampler (innermost fswlog frame, every ≈ "
                     f"{per * 1e3:.1f} ms): " + ", ".join(
                         f"`{f}` {c * per:.2f} s" for f, c in samp[:8]) + ".")
        lines.append("")
    wk = doc.get("worker_thread_samples_by_fswlog_function") or []
    if wk:
        per = doc["wall_s_under_profile"] / max(1, doc["n_samples"])
        lines.append("Worker threads (sampled, thread-seconds): " + ", ".join(
            f"`{f}` {c * per:.2f} s" for f, c in wk[:6]) + ".")
        lines.append("")
    tl = doc.get("rss_timeline") or []
    if tl:
        step = max(1, len(tl) // 10)
        lines.append("RSS over time: " + ", ".join(f"{t:.1f} s {r / 2**20:.0f}"
                                                   for t, r in tl[::step]) + " MiB.")
        lines.append("")
    return lines


def write_markdown(results: dict[str, Any], out: Path) -> None:
    old_analysis = old_parallel = None
    if out.exists():
        text = out.read_text(encoding="utf-8")
        if ANALYSIS_BEGIN in text and ANALYSIS_END in text:
            old_analysis = text[text.index(ANALYSIS_BEGIN): text.index(ANALYSIS_END)
                                + len(ANALYSIS_END)]
        if PARALLEL_BEGIN in text and PARALLEL_END in text:
            old_parallel = text[text.index(PARALLEL_BEGIN): text.index(PARALLEL_END)
                                + len(PARALLEL_END)]
    meta, mach = results["meta"], results["meta"]["machine"]
    v = mach["versions"]
    L: list[str] = ["# Benchmarks", ""]
    L += [README_PARAGRAPH, ""]
    if meta.get("quick"):
        L += ["**Quick run (100 k and 1 M samples only): not the full benchmark.**", ""]
    L += ["## Machine and run", ""]
    L += [f"- Date: {meta['date']}; harness wall time {meta['duration_s']:.0f} s",
          f"- Command: `{meta['command']}`",
          f"- CPU: {mach['cpu']}, {mach['logical_cpus']} logical cores "
          f"({mach['usable_cpus']} usable); RAM {mach['ram_bytes'] / 2**30:.1f} GiB; "
          f"{mach['platform']}",
          f"- Python {mach['python']}; numpy {v['numpy']}, numba {v['numba']} (llvmlite "
          f"{v['llvmlite']}), mcap {v['mcap']}, protobuf {v['protobuf']}, zstandard "
          f"{v['zstandard']}, pyarrow {v['pyarrow']}, rerun-sdk {v['rerun-sdk']}, fswlog "
          f"{v['fswlog']}",
          f"- Source: commit {mach['git'].get('commit', '?')[:12]}"
          + (f", with uncommitted changes in {', '.join(mach['git']['modified'])}"
             if mach["git"].get("modified") else ", clean"),
          f"- Load average at start / end: {meta.get('loadavg_start')} / "
          f"{meta.get('loadavg_end')}; CPU used by other processes during each section "
          f"(cores of {mach['logical_cpus']}): "
          + ", ".join(f"{k} {v}" for k, v in (meta.get("foreign_load_cores") or {}).items())
          + " (other work on the machine inflates timings)", ""]
    if results.get("errors"):
        L += ["**Sections that failed in this run:**", ""]
        for k, e in results["errors"].items():
            L.append(f"- {k}: `{e.splitlines()[-1] if e else '?'}`")
        L.append("")
    L += ["## Results against the targets", ""]
    rows = [[r["figure"], r["value"], r["target"], _met(r["met"]), r["note"]]
            for r in results["targets"]]
    L += _md_table(["figure", "measured", "target", "", "note"], rows)
    missed = [r for r in results["targets"] if r["met"] is False]
    L += ["", f"{len(missed)} of {sum(1 for r in results['targets'] if r['met'] is not None)} "
          "checked figures missed their target." if missed else "Every target met.", ""]

    L += ["## Details", "", "### Replay kernel (`fswlog.engine.run`)", ""]
    k = results.get("kernel") or {}
    rows = []
    for mode in ("twin", "twin_l1"):
        for n, d in (k.get("compiled", {}).get(mode) or {}).items():
            rows.append([mode, _fmt_n(int(n)), _fmt_rate(d["rate_best"]),
                         _fmt_rate(d["rate_median"]), f"{d['best_s'] * 1e3:.1f} ms",
                         f"{d.get('best_user_s', 0):.3f} / {d.get('best_sys_s', 0):.3f}",
                         f"{d.get('ratio_to_reference', float('nan')):.0f}×",
                         f"{100 * d['saturated_fraction']:.1f} / "
                         f"{100 * d['ill_conditioned_fraction']:.1f} %"])
        ref = k.get("reference", {}).get(mode)
        if ref:
            rows.append([f"{mode} (reference)", _fmt_n(ref["n"]), _fmt_rate(ref["rate_best"]),
                         "", f"{ref['best_s']:.2f} s",
                         f"{ref.get('best_user_s', 0):.2f} / {ref.get('best_sys_s', 0):.2f}",
                         "1×", ""])
    if rows:
        L += _md_table(["mode", "samples", "best", "median", "time", "user / sys s",
                        "vs reference", "saturated / ill-cond."], rows)
        L += ["", f"Kernel import + first call in the harness process: "
              f"{k.get('in_process_first_call_s', float('nan')):.2f} s (not in the figures). "
              "Each figure is one `engine.run` over the whole log (inputs prepared "
              "beforehand; the output block is allocated inside). The reference path is "
              f"timed once on the {_fmt_n(REF_ROWS)} log (it runs tens of µs per step).", ""]
    L += ["### MCAP (`/weld` channel, 8 float64 fields per sample)", ""]
    m = results.get("mcap") or {}
    rows = []
    for n, d in (m.get("fswlog") or {}).items():
        rows.append([_fmt_n(int(n)), _fmt_rate(d["write"]["rate_best"]),
                     _fmt_rate(d["read"]["rate_best"]), _fmt_rate(d["read_weldlog"]["rate_best"]),
                     f"{d['write'].get('ratio_to_plain', 0):.0f}× / "
                     f"{d['read'].get('ratio_to_plain', 0):.0f}×",
                     f"{d['bytes_per_sample']:.1f}", str(d["roundtrip_exact"]),
                     "pass" if (d.get("rerun_check") or {}).get("ok") else "FAIL"])
    if rows:
        L += _md_table(["samples", "write", "read (fswlog.mcap.read)", "read (dataset.read_mcap)",
                        "vs plain loop (w / r)", "bytes/sample", "exact round trip",
                        "rerun check"], rows)
        p = m.get("plain", {})
        if p.get("write") and p.get("read"):
            L += ["", f"Plain mcap-library loop on {_fmt_n(p['write']['n'])} rows: write "
                  f"{_fmt_rate(p['write']['rate_best'])} (mcap `Writer.add_message` per message "
                  f"+ protobuf `SerializeToString`, zstd chunks), read "
                  f"{_fmt_rate(p['read']['rate_best'])} (`make_reader(validate_crcs=True)."
                  f"iter_messages(log_time_order=False)` + `FromString` into numpy, on the file "
                  "fswlog wrote). It is timed on 100 k rows only and its per-sample rate is "
                  "used for the ratios at 1 M and 3.6 M (the loop is linear in the rows; "
                  "1 M rows would take ~10 s each way)."]
        L.append("")
    L += ["### End to end (`/usr/bin/time -v`, installed `fswlog` entry point)", ""]
    e = results.get("e2e") or {}
    rows = []
    for n, d in e.items():
        for c, cd in d["commands"].items():
            rows.append([_fmt_n(int(n)), c, f"{cd['best_s']:.2f}", f"{cd['median_s']:.2f}",
                         _mib(cd["max_rss_bytes"]), f"{cd['user_s']}", f"{cd['sys_s']}",
                         str(cd["minor_faults"])])
        rows.append([_fmt_n(int(n)), "**total**", f"**{d['best_total_s']:.2f}**", "",
                     f"**{_mib(d['peak_rss_bytes'])}**", "", "", ""])
    if rows:
        L += _md_table(["samples", "command", "best s", "median s", "peak RSS", "user s",
                        "sys s", "minor faults"], rows)
        L += ["", "Generated CSV: " + ", ".join(
            f"{_fmt_n(int(n))} → {d['csv_bytes'] / 1e6:.0f} MB (written in "
            f"{d['csv_write_s']:.1f} s), MCAP {(d['mcap_bytes'] or 0) / 1e6:.0f} MB, replay "
            f"MCAP {(d['replay_mcap_bytes'] or 0) / 1e6:.0f} MB" for n, d in e.items()) + ". "
            "Columns: " + ", ".join(f"`{c}`" for c in gen.CSV_COLUMNS) + " (thermocouple at "
            "10 Hz with empty cells and ~3 % dropouts; the replay runs closed loop: twin + "
            "observer + L1). Best of 3 runs at 100 k, of 2 above; totals are the best run's "
            "sum. The data are synthetic (benchmarks/gen.py): the RMSPE values mean nothing.", ""]
    c = results.get("cache") or {}
    if c.get("probe"):
        L += ["### numba cache", ""]
        rows = []
        for i, p in enumerate(c["probe"], 1):
            rows.append([f"probe process {i}", f"{p.get('first_call_s', float('nan')):.3f}",
                         f"{p.get('numba_import_s', float('nan')):.3f}",
                         str(p.get("cache_hits")), str(p.get("cache_misses")),
                         f"{p['debug_cache']['saved']} / {p['debug_cache']['loaded']}"])
        for i, r in enumerate(c.get("cli") or [], 1):
            rows.append([f"`fswlog replay` 100 k, process {i}",
                         f"{r.get('elapsed_s', r['wall_s']):.3f} (whole command)", "", "", "",
                         f"{r['numba_cache']['saved']} / {r['numba_cache']['loaded']}"])
        L += _md_table(["process (fresh NUMBA_CACHE_DIR, shared by the two)",
                        "first engine.run s", "numba import s", "cache hits", "cache misses",
                        "NUMBA_DEBUG_CACHE data saved / loaded"], rows)
        e2e_saved = [r["replay"].get("numba_cache", {}).get("saved")
                     for d in e.values() for r in d["runs"]]
        L += ["", "All e2e `fswlog replay` runs (default cache dir): 'data saved' lines "
              f"{e2e_saved} (0 = nothing compiled).", ""]
    prof = results.get("profile") or {}
    if prof:
        L += ["## Profiles (where the time and memory go)", "",
              "Each command run in-process by `benchmarks/profile_cli.py` on the largest "
              "log, under cProfile (times inflated by the profiler; C calls such as zstd, "
              "CRC32, file I/O and pyarrow appear as their own rows; time spent in worker "
              "threads shows up as the main thread's `acquire` of a lock) with an RSS and "
              "stack sampler.", ""]
        for name, doc in prof.items():
            L += _profile_md(name, doc)
    L += ["## Analysis", ""]
    L.append(old_analysis or f"{ANALYSIS_BEGIN}\n(no hand-written analysis yet)\n{ANALYSIS_END}")
    L.append("")
    if old_parallel:
        L += [old_parallel, ""]
    out.write_text("\n".join(L), encoding="utf-8")


# --- main ---------------------------------------------------------------------------------


SCALE_BEGIN = "<!-- scale:begin -->"
SCALE_END = "<!-- scale:end -->"

#: pandas' C parser on the same CSV, timed inside the process (the comparator of target 1);
#: ``comment="#"`` skips the generator's comment line, so every column parses as numbers.
_PANDAS = ("import sys, time, pandas as pd; t0 = time.perf_counter(); "
           "df = pd.read_csv(sys.argv[1], comment='#'); "
           "assert all(k == 'float64' or k == 'int64' for k in map(str, df.dtypes)), df.dtypes; "
           "print(time.perf_counter() - t0, len(df))")


def _secs(doc: dict[str, Any]) -> float:
    return float(doc.get("elapsed_s", doc["wall_s"]))


def bench_scale(sizes: tuple[int, ...], data: Data, tmp: Path) -> dict[str, Any]:
    """Issue #14's figures, each next to its comparator in the same run: the three commands
    of the end to end vs the pandas parse of the same CSV, a campaign of that one weld,
    replay vs ``cp`` of its input and output, bytes per sample written, peak RSS of every
    command at each size (flat memory: the largest size vs 1 M), and ``view --save``
    with the defaults (peak RSS, ``.rrd`` bytes per sample)."""
    res: dict[str, Any] = {}
    big = [n for n in sizes if n >= 1_000_000] or [max(sizes)]
    for n in big:
        d = tmp / f"scale_{n}"
        d.mkdir()
        csv_path, _toml = gen.write_weld_files(n, d, cols=data.cols(n))
        mcap_path, rep = d / f"bench_{n}.mcap", d / f"bench_{n}.replay.mcap"
        doc: dict[str, Any] = {"n": n, "csv_bytes": csv_path.stat().st_size, "commands": {}}
        pd_run = run_timed([sys.executable, "-c", _PANDAS, csv_path], cwd=d, workdir=tmp)
        doc["pandas"] = public(pd_run)
        doc["pandas_parse_s"] = (float(pd_run["_stdout"].split()[0]) if pd_run["ok"]
                                 else None)
        steps = (("ingest", [FSWLOG, "ingest", csv_path, "-o", mcap_path, "--force"]),
                 ("replay", [FSWLOG, "replay", mcap_path, "-o", rep, "--force"]),
                 ("report", [FSWLOG, "report", "rmspe", rep]),
                 ("info", [FSWLOG, "info", rep]),
                 ("export", [FSWLOG, "export", rep, "-o", d / "out.parquet", "--force"]),
                 ("view", [FSWLOG, "view", rep, "--save", d / "out.rrd", "--force"]))
        for name, cmd in steps:
            out = run_timed(cmd, cwd=d, workdir=tmp)
            doc["commands"][name] = public(out)
            progress(f"scale n={n:>9,} {name}: {_secs(out):.2f} s, "
                     f"{out.get('max_rss_kb', 0) / 1024:.0f} MiB"
                     + ("" if out["ok"] else f" FAILED {out['stderr_tail'][-200:]}"))
        cp = [run_timed(["cp", src, d / f"copy{i}"], workdir=tmp)
              for i, src in enumerate((mcap_path, rep))]
        doc["cp_input_output_s"] = sum(c["wall_s"] for c in cp)  # finer than time -v
        doc["mcap_bytes"] = mcap_path.stat().st_size if mcap_path.exists() else None
        doc["replay_bytes"] = rep.stat().st_size if rep.exists() else None
        rrd = d / "out.rrd"
        doc["rrd_bytes"] = rrd.stat().st_size if rrd.exists() else None
        if n == max(big):
            camp_in = d / "campaign_in"
            camp_in.mkdir()
            for p in (csv_path, _toml):
                os.link(p, camp_in / p.name)
            out = run_timed([FSWLOG, "campaign", camp_in, "-o", d / "campaign_out"], cwd=d,
                            workdir=tmp)
            doc["campaign"] = public(out)
            progress(f"scale n={n:>9,} campaign: {_secs(out):.2f} s")
        res[str(n)] = doc
        subprocess.run(["rm", "-rf", str(d)], check=False)
    return res


def scale_targets(scale: dict[str, Any]) -> list[dict[str, Any]]:
    """Issue #14's targets from :func:`bench_scale`, with the ratio each is judged by."""
    rows: list[dict[str, Any]] = []
    if not scale:
        return rows
    sizes = sorted(int(k) for k in scale)
    top = scale[str(sizes[-1])]
    n = top["n"]
    c = top["commands"]

    def add(figure: str, value: str, target: str, met: bool | None) -> None:
        rows.append({"figure": figure, "value": value, "target": target, "met": met})

    pd_s = top.get("pandas_parse_s")
    e2e = sum(_secs(c[k]) for k in ("ingest", "replay", "report"))
    if pd_s:
        add(f"1 end to end ingest + replay + report rmspe, {_fmt_n(n)} samples",
            f"{e2e:.1f} s = {e2e / pd_s:.1f}× pandas.read_csv ({pd_s:.2f} s)", "≤ 3×",
            e2e / pd_s <= 3)
        if "campaign" in top:
            cs = _secs(top["campaign"])
            add(f"1 campaign of that one weld (ingest, replay, report, view), {_fmt_n(n)}",
                f"{cs:.1f} s = {cs / pd_s:.1f}× pandas", "≤ 2×", cs / pd_s <= 2)
    cp_s = max(top["cp_input_output_s"], 1e-3)
    rs = _secs(c["replay"])
    add(f"2 replay vs cp of its input and output, {_fmt_n(n)}",
        f"{rs:.1f} s = {rs / cp_s:.1f}× cp ({cp_s:.2f} s)", "≤ 4×", rs / cp_s <= 4)
    if top.get("replay_bytes"):
        b = top["replay_bytes"] / n
        add(f"2 replay output bytes per sample, {_fmt_n(n)}", f"{b:.0f} B/sample", "≤ 100",
            b <= 100)
    if len(sizes) >= 2 and sizes[0] >= 1_000_000:
        low = scale[str(sizes[0])]["commands"]
        for k in ("ingest", "replay", "report", "export", "view", "info"):
            a, b = low[k].get("max_rss_kb"), c[k].get("max_rss_kb")
            if a and b:
                add(f"3 flat memory: {k} peak RSS {_fmt_n(n)} / {_fmt_n(sizes[0])}",
                    f"{b / 1024:.0f} / {a / 1024:.0f} MiB = {b / a:.2f}×", "≤ 1.2×",
                    b / a <= 1.2)
    v = c["view"]
    if v.get("max_rss_kb"):
        add(f"4 view --save peak RSS, {_fmt_n(n)}", f"{v['max_rss_kb'] / 2**20:.2f} GiB",
            "≤ 1.5 GiB", v["max_rss_kb"] <= 1.5 * 2**20)
    if top.get("rrd_bytes"):
        b = top["rrd_bytes"] / n
        add(f"4 view .rrd bytes per sample, {_fmt_n(n)}", f"{b:.0f} B/sample", "≤ 200",
            b <= 200)
    return rows


def scale_markdown(results: dict[str, Any]) -> str:
    """The "Performance at scale" section of BENCHMARKS.md, between its markers."""
    meta, scale = results["meta"], results.get("scale") or {}
    mach = meta["machine"]
    L = [SCALE_BEGIN, "## Performance at scale (issue #14)", "",
         f"- Date: {meta['date']}; command: `{meta['command']}`",
         f"- Machine: {mach['cpu']}, {mach['logical_cpus']} logical cores; RAM "
         f"{mach['ram_bytes'] / 2**30:.1f} GiB; {mach['platform']}",
         "- One run of each command under `/usr/bin/time -v` as a user runs it (a new "
         "process each); the comparators (pandas.read_csv of the same CSV inside one "
         "process, `cp` of replay's input and output) in the same run.", "",
         "| target | figure | value | target | met |", "|---|---|---|---|---|"]
    for r in scale_targets(scale):
        fig, num = r["figure"].split(" ", 1)
        L.append(f"| {fig} | {num} | {r['value']} | {r['target']} | "
                 f"{'met' if r['met'] else 'missed' if r['met'] is False else ''} |")
    L += ["", "| samples | command | wall [s] | peak RSS [MiB] |", "|---|---|---|---|"]
    for k, doc in sorted(scale.items(), key=lambda kv: int(kv[0])):
        rows = [("pandas.read_csv", doc["pandas"])] + list(doc["commands"].items())
        if "campaign" in doc:
            rows.append(("campaign", doc["campaign"]))
        for name, c in rows:
            L.append(f"| {_fmt_n(int(k))} | {name} | {_secs(c):.2f} | "
                     f"{c.get('max_rss_kb', 0) / 1024:.0f} |")
    L += ["", SCALE_END]
    return "\n".join(L)


def splice_scale(results: dict[str, Any], out: Path) -> None:
    """Write the scale section into *out*: replace the one between the markers, or append
    it; the rest of the file is kept."""
    text = out.read_text(encoding="utf-8") if out.exists() else "# Benchmarks\n"
    block = scale_markdown(results)
    if SCALE_BEGIN in text and SCALE_END in text:
        a, b = text.index(SCALE_BEGIN), text.index(SCALE_END) + len(SCALE_END)
        text = text[:a] + block + text[b:]
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    out.write_text(text, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    # the commands run as a user's install runs them: with their bytecode cached (an
    # environment that sets PYTHONDONTWRITEBYTECODE recompiles fswlog's modules in every
    # process, 0.5-0.8 s here, which no user pays)
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="100 k and 1 M samples only")
    ap.add_argument("--out", type=Path, help="Markdown report (default BENCHMARKS.md, "
                    "or benchmarks/BENCHMARKS.quick.md with --quick)")
    ap.add_argument("--json", type=Path, help="raw results (default benchmarks/results.json, "
                    "or benchmarks/results.quick.json with --quick)")
    ap.add_argument("--no-profile", action="store_true", help="skip the profile section")
    ap.add_argument("--sizes", type=int, nargs="+", help="log sizes instead of the defaults "
                    "(for trying the harness; the report then is not the benchmark)")
    ap.add_argument("--only", nargs="+",
                    choices=["kernel", "mcap", "e2e", "cli", "cache", "scale"],
                    help="run only these sections (--only scale: the other sections of the "
                         "report are kept as they are)")
    args = ap.parse_args(argv)
    out = args.out or (HERE / "BENCHMARKS.quick.md" if args.quick else REPO / "BENCHMARKS.md")
    jout = args.json or (HERE / ("results.quick.json" if args.quick else "results.json"))
    if args.only == ["scale"] and not args.json:
        jout = HERE / "results.scale.json"  # the full run's results stay
    sizes = tuple(sorted(args.sizes)) if args.sizes else QUICK_SIZES if args.quick else FULL_SIZES
    sections = args.only or ["kernel", "mcap", "e2e", "cli", "cache", "scale"]
    for exe in (FSWLOG,):
        if not exe.exists():
            print(f"error: {exe} not found (install fswlog into this interpreter's "
                  "environment)", file=sys.stderr)
            return 1
    cmd = [os.path.relpath(sys.executable, REPO) if sys.executable.startswith(str(REPO))
           else sys.executable, os.path.relpath(__file__, REPO), *sys.argv[1:]]
    results: dict[str, Any] = {
        "meta": {"date": datetime.date.today().isoformat(), "command": shlex.join(cmd),
                 "sizes": list(sizes), "quick": args.quick, "machine": machine(),
                 "loadavg_start": loadavg(), "targets": TARGETS},
        "errors": {},
    }
    progress(f"fswlog benchmarks, sizes {', '.join(f'{n:,}' for n in sizes)}; "
             f"{results['meta']['machine']['cpu']}")
    data = Data()
    with tempfile.TemporaryDirectory(prefix="fswlog-bench-") as tmpdir:
        tmp = Path(tmpdir)

        def section(name: str, fn: Callable[[], Any]) -> Any:
            if name not in sections:
                return None
            progress(f"--- {name}")
            fl = ForeignLoad()
            try:
                with fl:
                    return fn()
            except Exception:  # noqa: BLE001 - keep going, report the failure
                tb = traceback.format_exc()
                results["errors"][name] = tb
                progress(f"section {name} FAILED:\n{tb}")
                return None
            finally:
                results["meta"].setdefault("foreign_load_cores", {})[name] = (
                    None if getattr(fl, "cores", None) is None else round(fl.cores, 2))
                progress(f"    other processes used {getattr(fl, 'cores', None) or 0:.2f} "
                         f"cores during {name}")

        for n in sizes:
            data.cols(n)
        results["meta"]["generate_s"] = {str(k): v for k, v in data.gen_s.items()}
        results["kernel"] = section("kernel", lambda: bench_kernel(sizes, data, tmp))
        results["mcap"] = section("mcap", lambda: bench_mcap(sizes, data, tmp))
        e2e = section("e2e", lambda: bench_e2e(sizes, data, tmp,
                                               profile=not args.no_profile))
        if e2e:
            results["e2e"], results["profile"] = e2e
        results["cli"] = section("cli", lambda: bench_cli(tmp))
        results["cache"] = section("cache", lambda: bench_cache(data, tmp))
        results["scale"] = section("scale", lambda: bench_scale(sizes, data, tmp))
    results["meta"]["loadavg_end"] = loadavg()
    results["meta"]["duration_s"] = time.perf_counter() - _T0
    try:
        results["targets"] = targets(results) if sections != ["scale"] else []
        results["targets"] += [dict(r, note="") for r in scale_targets(results.get("scale") or {})]
    except Exception:  # noqa: BLE001
        results["errors"]["targets"] = traceback.format_exc()
        results["targets"] = []
    jout.parent.mkdir(parents=True, exist_ok=True)
    jout.write_text(json.dumps(results, indent=1, default=str), encoding="utf-8")
    if sections != ["scale"]:
        write_markdown(results, out)
    if results.get("scale"):
        splice_scale(results, out)
    progress(f"wrote {out} and {jout}")
    for r in results["targets"]:
        print(f"{'MET   ' if r['met'] else 'MISSED' if r['met'] is False else '      '} "
              f"{r['figure']}: {r['value']} (target {r['target']}) {r['note']}")
    return 1 if results["errors"] else 0


if __name__ == "__main__":
    sys.exit(main())
