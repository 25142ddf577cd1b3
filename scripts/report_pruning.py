#!/usr/bin/env python3
"""Pruning report: writes book/src/reports/pruning.md.

For each committed scene, pruned (what the scene reaches) against not pruned (the whole
library, or everything created), all measured here:
  * permutations and pack bytes: `downpour build --scene S` against `downpour build`;
  * cold compile time: the same two builds with `--no-cache --jobs 2`, median of N runs;
  * shader code: the flattened sources of the scene's stages with whole include modules
    against the functions each stage reaches (`snapshot --flatten [--whole-modules]`);
  * device memory: `downpour render` of the scene against the same render with
    `--keep-unused`, which creates every pass, target and texture the frame graph knows.

Run: python3 scripts/report_pruning.py [--runs N]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BIN = ROOT / "target/release/downpour"


def run(args, **kw):
    return subprocess.run([str(BIN), *args], check=True, capture_output=True, text=True, cwd=ROOT, **kw)


def timed_build(extra, out, runs):
    times = []
    report = None
    for _ in range(runs):
        start = time.perf_counter()
        res = run(["build", "--no-cache", "--jobs", "2", "--json", "--out", str(out), *extra])
        times.append(time.perf_counter() - start)
        report = json.loads(res.stdout)
    return statistics.median(times), report


def source_stats(folder):
    files = [p for p in Path(folder).rglob("*") if p.is_file()]
    return sum(len(p.read_bytes()) for p in files), sum(code_lines(p.read_text()) for p in files), len(files)


def code_lines(text):
    # Pruning blanks removed functions (line numbers stay right for diagnostics): count the rest.
    return sum(1 for line in text.splitlines() if line.strip())


def render_memory(scene, pack, work, extra):
    out = work / ("render" + "".join(extra).replace("-", "_"))
    run(["render", str(scene), "--pack", str(pack), "--frames", "1", "--out", str(out), *extra])
    return json.loads((out / "report.json").read_text())["memory"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--locked", "-q"], check=True, cwd=ROOT)
    work = Path(tempfile.mkdtemp(prefix="downpour-pruning-"))
    library_pack = work / "library.pack"
    lib_time, lib_report = timed_build([], library_pack, args.runs)
    scenes = sorted(p.parent.name for p in (ROOT / "scenes").glob("*/scene.toml"))
    rows, code_rows, memory_rows, shader_rows = [], [], [], []
    mib = lambda b: b / (1 << 20)
    for name in scenes:
        scene = ROOT / "scenes" / name / "scene.toml"
        pack = work / f"{name}.pack"
        t, rep = timed_build(["--scene", str(scene)], pack, args.runs)
        rows.append(f"| {name} | {rep['permutations']} / {lib_report['permutations']} | "
                    f"{rep['bytes']:,} / {lib_report['bytes']:,} | {t:.3f} / {lib_time:.3f} | "
                    f"{lib_time / t:.1f}× |")
        whole, pruned = work / f"{name}-whole", work / f"{name}-pruned"
        run(["snapshot", "--flatten", "--whole-modules", "--scene", str(scene), "--out", str(whole)])
        run(["snapshot", "--flatten", "--scene", str(scene), "--out", str(pruned)])
        wb, wl, n = source_stats(whole)
        pb, pl, _ = source_stats(pruned)
        code_rows.append(f"| {name} | {n} | {wl:,} → {pl:,} | {wb:,} → {pb:,} | {100 * (1 - pb / wb):.1f}% |")
        if name == "toyshop":
            for f in sorted(p for p in whole.rglob("*") if p.is_file()):
                rel = f.relative_to(whole)
                a, b = f.read_text(), (pruned / rel).read_text()
                shader_rows.append(f"| `{rel}` | {code_lines(a)} → {code_lines(b)} | {len(a):,} → {len(b):,} |")
        used = render_memory(scene, pack, work, [])
        everything = render_memory(scene, pack, work, ["--keep-unused"])
        memory_rows.append(
            f"| {name} | {mib(used['render_targets']):.2f} / {mib(everything['render_targets']):.2f} | "
            f"{mib(used['textures']):.2f} / {mib(everything['textures']):.2f} | "
            f"{mib(used['buffers']):.2f} / {mib(everything['buffers']):.2f} | "
            f"{mib(used['total']):.2f} / {mib(everything['total']):.2f} |")
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    lines = [
        "# Leaving out what a scene does not need",
        "",
        f"Produced by `python3 scripts/report_pruning.py --runs {args.runs}` on {os.cpu_count()} cores ({cpu});",
        "compile times are medians of cold builds (`--no-cache --jobs 2`), memory is what `downpour render`",
        "allocates on lavapipe for one frame at the scene's resolution. Each cell is *pruned / not pruned*.",
        "",
        "## Permutations, pack bytes and compile time",
        "",
        "| scene | permutations | pack bytes | cold compile (s) | faster |",
        "|---|---:|---:|---:|---:|",
        *rows,
        "",
        "## Shader code: whole include modules against the functions each stage reaches",
        "",
        "Non-blank lines and bytes of the scene's stages with their include modules inlined (what",
        "glslang reads; removed functions leave blank lines so that line numbers stay right);",
        "the SPIR-V is the same either way (`tests/pruning.rs` compiles both and compares).",
        "",
        "| scene | stages | lines | bytes | removed |",
        "|---|---:|---:|---:|---:|",
        *code_rows,
        "",
        "Per shader, for the ToyShop corner:",
        "",
        "| stage | lines | bytes |",
        "|---|---:|---:|",
        *shader_rows,
        "",
        "## Device memory (MiB): the scene's passes against every pass the frame graph knows",
        "",
        "| scene | render targets | textures | buffers | total |",
        "|---|---:|---:|---:|---:|",
        *memory_rows,
        "",
        "The small scenes turn off shadows, glow or ripples, and do not get the 1024² shadow map, the",
        "glow chain or the ripple lattice; the ToyShop corner turns every effect on, so all of its",
        "passes are needed and pruning saves there in permutations, pack bytes and compile time only.",
        "",
    ]
    (ROOT / "book/src/reports/pruning.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
