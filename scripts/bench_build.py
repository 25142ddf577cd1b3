#!/usr/bin/env python3
"""Build-performance benchmark: writes book/src/reports/build-performance.md.

Measures, on this machine, with medians over repeated runs:
  * cold build (empty cache) of the whole material library, `--jobs 2`;
  * no-op rebuild (nothing changed);
  * rebuild after editing one material (and how many sources it recompiled);
  * the baseline: the same permutations compiled by one `glslangValidator` process per
    shader stage, two at a time (what a Makefile build step with `make -j2` does), from the
    flattened sources that `downpour snapshot --flatten` writes.

Run: python3 scripts/bench_build.py [--runs N]
"""

import argparse
import concurrent.futures
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BIN = ROOT / "target" / "release" / "downpour"


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def timed(cmd, **kw):
    start = time.perf_counter()
    out = run(cmd, **kw)
    return time.perf_counter() - start, out


def build(lib, out, cache, extra=()):
    cmd = [str(BIN), "build", "--materials", str(lib / "materials"), "--includes", str(lib / "includes"),
           "--out", str(out), "--cache", str(cache), "--jobs", "2", "--json", *extra]
    t, res = timed(cmd)
    return t, json.loads(res.stdout)


def baseline(flat_dir, spv_dir):
    files = sorted(p for p in flat_dir.rglob("*") if p.suffix in (".vert", ".frag", ".comp"))

    def one(p):
        out = spv_dir / (p.relative_to(flat_dir).as_posix().replace("/", "__") + ".spv")
        subprocess.run(["glslangValidator", "-V", "--target-env", "vulkan1.2", "-o", str(out), str(p)],
                       check=True, capture_output=True)

    start = time.perf_counter()
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(one, files))
    return time.perf_counter() - start, len(files)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "book/src/reports/build-performance.md"))
    args = ap.parse_args()

    run(["cargo", "build", "--release", "--locked", "-q"], cwd=ROOT)
    work = Path(tempfile.mkdtemp(prefix="downpour-bench-"))
    lib = work / "lib"
    shutil.copytree(ROOT / "materials", lib / "materials")
    shutil.copytree(ROOT / "includes", lib / "includes")

    cold, cold_report = [], None
    for i in range(args.runs):
        t, cold_report = build(lib, work / f"cold{i}.pack", work / f"cache-cold{i}")
        cold.append(t)

    cache = work / "cache"
    pack = work / "library.pack"
    build(lib, pack, cache)
    noop, noop_compiled = [], []
    for _ in range(max(5, args.runs)):
        t, r = build(lib, pack, cache)
        noop.append(t)
        noop_compiled.append(r["compile"]["compiled"])

    edits, edit_compiled = [], []
    material = lib / "materials" / "street" / "wet_pavement.toml"
    original = material.read_text()
    for i in range(args.runs):
        material.write_text(original.replace("SurfaceOut surface(SurfaceIn s) {",
                                             f"SurfaceOut surface(SurfaceIn s) {{\n    // edit {i}\n", 1))
        t, r = build(lib, pack, cache)
        edits.append(t)
        edit_compiled.append(r["compile"]["compiled"])
    material.write_text(original)

    flat = work / "flat"
    run([str(BIN), "snapshot", "--flatten", "--materials", str(lib / "materials"), "--includes",
         str(lib / "includes"), "--out", str(flat)])
    base, nfiles = [], 0
    for i in range(args.runs):
        spv = work / f"spv{i}"
        spv.mkdir()
        t, nfiles = baseline(flat, spv)
        base.append(t)

    # What one compiler process costs before it sees a real shader: start-up and glslang's
    # built-in symbol tables, paid once per process.
    trivial = work / "trivial.comp"
    trivial.write_text("#version 450\nlayout(local_size_x = 1) in;\nvoid main() {}\n")
    startup = []
    for _ in range(5):
        t, _ = timed(["glslangValidator", "-V", "-o", str(work / "trivial.spv"), str(trivial)])
        startup.append(t)

    med = statistics.median
    cpu = platform.processor() or platform.machine()
    try:
        model = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
    except (OSError, StopIteration):
        model = cpu
    validator = run(["glslangValidator", "--version"]).stdout.splitlines()[0]
    lines = [
        "# Build performance",
        "",
        "Produced by `python3 scripts/bench_build.py` (medians of "
        f"{args.runs} runs; no-op rebuild {max(5, args.runs)} runs), on {os.cpu_count()} cores ({model}).",
        "Each figure is the wall time of one `downpour build --jobs 2` process, start to exit.",
        "",
        f"Library: {cold_report['materials']} materials, {cold_report['permutations']} permutations, "
        f"{cold_report['compile']['stage_sources']} shader stages of which "
        f"{cold_report['compile']['unique_sources']} distinct sources, "
        f"{cold_report['unique_modules']} unique SPIR-V modules, pack {cold_report['bytes']} bytes.",
        "",
        "| build | median (s) | runs (s) | compiled |",
        "|---|---:|---|---:|",
        f"| cold (empty cache) | {med(cold):.3f} | {', '.join(f'{t:.3f}' for t in cold)} | {cold_report['compile']['compiled']} |",
        f"| no-op rebuild | {med(noop):.3f} | {', '.join(f'{t:.3f}' for t in noop)} | {max(noop_compiled)} |",
        f"| after editing `wet_pavement.toml` | {med(edits):.3f} | {', '.join(f'{t:.3f}' for t in edits)} | {max(edit_compiled)} |",
        f"| baseline: {nfiles} × `glslangValidator`, 2 parallel | {med(base):.3f} | {', '.join(f'{t:.3f}' for t in base)} | {nfiles} |",
        "",
        f"Cold build against the baseline: **{med(base) / med(cold):.1f}× faster** (target ≥ 5×). "
        f"No-op rebuild: **{med(noop):.3f} s** (target < 0.5 s). "
        f"An edit to one material recompiled **{max(edit_compiled)}** of {cold_report['compile']['unique_sources']} sources.",
        "",
        "Why the cold build is faster than the baseline: the baseline starts one compiler process per",
        f"stage, and one process compiling an empty compute shader already takes {med(startup) * 1000:.0f} ms",
        "(median of 5: process start and glslang's built-in symbol tables, which an in-process compiler",
        "builds once); and it compiles every stage, including those whose generated source is identical",
        "to another's, where `downpour build` compiles each distinct source once, on a thread pool.",
        f"The baseline compiles the flattened sources and so does no generation work at all ({validator}).",
        "",
    ]
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
