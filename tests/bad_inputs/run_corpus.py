#!/usr/bin/env python3
"""Runs the hetsim CLI on every case of cases.json and checks what it promises
(docs/reliability.md): the expected exit status within a time and memory
bound; on failure exactly one short line on stderr holding the case's
substrings (the file, the field or flag, the value), nothing on stdout; no
output left behind (the --out/--report targets, no *.tmp* beside them).

    tests/bad_inputs/run_corpus.py --cli build/hetsim [--timeout 30] [--memory-mib 1024] [-k NAME]

Under a sanitizer build (ASAN_OPTIONS or UBSAN_OPTIONS set) the address-space
bound is off, as ASan reserves terabytes of shadow memory, and any sanitizer
report in the output fails the case. Exit status 0 when every case passes.
Standard library only.
"""
import argparse
import concurrent.futures
import json
import os
import resource
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
# Every case passes at 512 MiB here; at 256 MiB PoCL cannot even list the
# devices. Twice the need leaves room for another machine's PoCL and oneTBB
# and still catches a read or a placement that grows without bound.
DEFAULT_MEMORY_MIB = 1024
MAX_LINE = 300  # a short line: the path and value are cut at 60 bytes
SIZE_BOUND = 64 << 20  # kMaxSceneFileBytes, host/bounded_file.h
SANITIZER_REPORTS = ["ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:", "ERROR: ThreadSanitizer",
                     "WARNING: MemorySanitizer", "SUMMARY: UndefinedBehaviorSanitizer"]


def write(path, data):
    with open(path, "wb") as f:
        f.write(data)


MINIMAL = {"domain": {"min": [0, 0], "max": [1, 1]}, "material": {"stiffness": 100000, "restitution": 0.5},
           "small": {"radius": 0.01, "density": 1, "particles": [[0.5, 0.5, 0, 0]]}}


def with_field(key, value_text):
    """MINIMAL's text with one more top-level field, `value_text` as written."""
    return (json.dumps(MINIMAL)[:-1] + f', "{key}": ' + value_text + "}").encode()


def make_scene(kind, tmp):
    """Creates the case's input in `tmp` and returns its path (or None: skip, with the reason)."""
    path = os.path.join(tmp, "scene.json")
    if kind == "fifo":
        os.mkfifo(path)  # no writer: opening it to read would block
    elif kind == "directory":
        os.mkdir(path)
    elif kind == "dangling_symlink":
        os.symlink(os.path.join(tmp, "nowhere.json"), path)
    elif kind == "symlink_to_directory":
        os.symlink(tmp, path)
    elif kind == "sparse_over_bound":
        with open(path, "wb") as f:
            f.write(b"{")
            f.truncate(SIZE_BOUND + 1)  # sparse: no disk used
    elif kind == "sparse_at_bound_nul":
        with open(path, "wb") as f:  # exactly at the bound, read whole: NUL bytes after '{'
            f.write(b"{")
            f.truncate(SIZE_BOUND)
    elif kind == "deep_arrays_100000":
        write(path, b"[" * 100000 + b"]" * 100000)
    elif kind == "deep_objects_100000":
        write(path, b'{"a":' * 100000 + b"1" + b"}" * 100000)
    elif kind == "huge_unknown_key":
        write(path, with_field("k" * (1 << 20), "1"))
    elif kind == "huge_string_value":
        scene = json.loads(json.dumps(MINIMAL))
        scene["small"]["fluid"] = {"solver": "s" * (1 << 20)}
        write(path, json.dumps(scene).encode())
    elif kind == "huge_array_value":
        write(path, with_field("gravity", "[" + ",".join(["0"] * 1000000) + "]"))
    elif kind == "unreadable_file":
        if os.geteuid() == 0:
            return None, "root reads a file of mode 000"
        write(path, json.dumps(MINIMAL).encode())
        os.chmod(path, 0)
    elif kind == "long_path":
        return os.path.join(tmp, "p" * 100000 + ".json"), None  # over NAME_MAX and PATH_MAX
    else:
        raise ValueError(f"unknown make: {kind}")
    return path, None


def expand(text, values):
    for key, value in values.items():
        text = text.replace("{" + key + "}", value)
    return text


def limit_memory(mib):
    def apply():
        os.setsid()  # its own process group, so a timeout kills PoCL's threads' process too
        if mib:
            resource.setrlimit(resource.RLIMIT_AS, (mib << 20, mib << 20))
    return apply


def run_case(case, cli, good, timeout, memory_mib, keep):
    """Returns (name, problems, seconds, skipped reason)."""
    tmp = tempfile.mkdtemp(prefix="hetsim_corpus_")
    try:
        outdir = os.path.join(tmp, "outputs")
        os.mkdir(outdir)
        values = {"tmp": tmp, "outdir": outdir, "good": good, "out": os.path.join(outdir, "out.csv"),
                  "report": os.path.join(outdir, "report.json")}
        if "make" in case:
            scene, skip = make_scene(case["make"], tmp)
            if skip:
                return case["name"], [], 0.0, skip
            values["scene"] = scene
        elif "scene" in case:
            values["scene"] = os.path.join(HERE, case["scene"])
        if case.get("make_output") == "fifo":
            os.mkfifo(os.path.join(tmp, "fifo"))
        old = b"old output\n"
        if case.get("keep_old"):
            for name in ["out.csv", "report.json"]:
                write(os.path.join(outdir, name), old)
        before = set(os.listdir(outdir))
        args = [cli] + [expand(a, values) for a in case["args"]]
        start = time.monotonic()
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                                preexec_fn=limit_memory(memory_mib), cwd=tmp)
        try:
            stdout, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            return case["name"], [f"still running after {timeout} s (killed)"], time.monotonic() - start, None
        seconds = time.monotonic() - start
        problems = check(case, values, proc.returncode, stdout, stderr, outdir, before, old)
        if problems and keep:
            problems.append(f"command: {' '.join(a[:200] for a in args)}")
        return case["name"], problems, seconds, None
    finally:
        for root, dirs, _ in os.walk(tmp):  # an unreadable file or folder must not stop the clean-up
            for d in dirs:
                os.chmod(os.path.join(root, d), 0o700)
        shutil.rmtree(tmp, ignore_errors=True)


def check(case, values, status, stdout, stderr, outdir, before, old):
    problems = []
    text = stderr.decode("utf-8", "replace")
    out_text = stdout.decode("utf-8", "replace")
    for report in SANITIZER_REPORTS:
        if report in text or report in out_text:
            problems.append(f"sanitizer report: {report}")
    if status < 0:
        problems.append(f"killed by signal {signal.Signals(-status).name}")
    elif status != case["exit"]:
        problems.append(f"exit status {status}, expected {case['exit']}")
    if case["exit"] == 0:
        if text:
            problems.append(f"stderr not empty: {text[:300]!r}")
        if case.get("stdout") and not out_text:
            problems.append("nothing on stdout")
        for name in case.get("produces", []):
            if not os.path.exists(os.path.join(outdir, name)):
                problems.append(f"no output {name}")
        left = [n for n in os.listdir(outdir) if ".tmp" in n]
        if left:
            problems.append(f"temporary files left: {left}")
        return problems
    lines = text.split("\n")
    if len(lines) != 2 or lines[1] != "":
        problems.append(f"{len(text.splitlines())} lines on stderr, expected one: {text[:400]!r}")
    # The paths the case itself gave (the corpus's folder, the temporary
    # one) count as one word each: the bound is on what the CLI adds.
    measured = lines[0]
    for key in sorted(["scene", "good", "out", "report", "outdir", "tmp"], key=lambda k: -len(values.get(k, ""))):
        if values.get(key):
            measured = measured.replace(values[key], "PATH")
    if len(measured) >= MAX_LINE:
        problems.append(f"a line of {len(measured)} characters (paths counted as 4): {lines[0][:200]!r}...")
    for want in case["expect"]:
        want = expand(want, values)[:190]  # a path is quoted up to 200 bytes (kMaxQuotedPath)
        if want not in text:
            problems.append(f"no {want[:100]!r} in {text[:300]!r}")
    if stdout:
        problems.append(f"stdout not empty: {out_text[:200]!r}")
    after = set(os.listdir(outdir))
    if after != before:
        problems.append(f"left behind: {sorted(after - before)[:5]}")
    if case.get("keep_old"):
        for name in before:
            with open(os.path.join(outdir, name), "rb") as f:
                if f.read() != old:
                    problems.append(f"{name} was changed")
    return problems


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cli", required=True, help="the hetsim executable")
    parser.add_argument("--timeout", type=float, default=30, help="seconds a case may take (default 30)")
    parser.add_argument("--memory-mib", type=int, default=None,
                        help="address-space bound per case, MiB (default 1024; 0: none, the default under a sanitizer)")
    parser.add_argument("--jobs", type=int, default=2, help="cases run at once (default 2)")
    parser.add_argument("-k", dest="filter", default="", help="only cases whose name contains this")
    parser.add_argument("-v", "--verbose", action="store_true", help="print every case and its time")
    o = parser.parse_args()
    sanitized = any(k in os.environ for k in ["ASAN_OPTIONS", "UBSAN_OPTIONS", "LSAN_OPTIONS"])
    memory = o.memory_mib if o.memory_mib is not None else (0 if sanitized else DEFAULT_MEMORY_MIB)
    cli = os.path.abspath(o.cli)
    with open(os.path.join(HERE, "cases.json")) as f:
        corpus = json.load(f)
    good = os.path.join(HERE, corpus["good_scene"])
    cases = [c for c in corpus["cases"] if o.filter in c["name"]]
    start = time.monotonic()
    failed, skipped, times = [], [], []
    with concurrent.futures.ThreadPoolExecutor(max_workers=o.jobs) as pool:
        futures = [pool.submit(run_case, c, cli, good, o.timeout, memory, True) for c in cases]
        for future in futures:
            name, problems, seconds, skip = future.result()
            times.append((seconds, name))
            if skip:
                skipped.append(f"{name} ({skip})")
            elif problems:
                failed.append(name)
                print(f"FAIL {name}:\n  " + "\n  ".join(problems))
            elif o.verbose:
                print(f"ok   {name} ({seconds:.2f} s)")
    slowest = sorted(times, reverse=True)[:3]
    print(f"{len(cases) - len(failed) - len(skipped)} of {len(cases)} cases passed, {len(failed)} failed, "
          f"{len(skipped)} skipped, in {time.monotonic() - start:.1f} s "
          f"(memory bound {f'{memory} MiB' if memory else 'off'}; slowest: "
          + ", ".join(f"{n} {s:.2f} s" for s, n in slowest) + ")")
    for s in skipped:
        print(f"skipped {s}")
    return 1 if failed or not cases else 0


if __name__ == "__main__":
    sys.exit(main())
