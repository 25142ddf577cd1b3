#!/usr/bin/env python3
"""Runtime-performance benchmark: writes book/src/reports/runtime-performance.md.

Two steps, so that the GPU figures can be taken on another machine:

  measure   render the ToyShop scene at each size with `downpour render`, keep each size's
            report.json and one frame, and write them to a JSON file;
  report    combine one or more measurement files into the report, with the image difference
            between the frames that two devices rendered at the same size.

  python3 scripts/bench_runtime.py measure --sizes 640x360,1280x720 --out target/bench/lavapipe.json
  python3 scripts/bench_runtime.py measure --sizes 640x360,1920x1080 --device 0 --out nvidia.json
  python3 scripts/bench_runtime.py report after@lavapipe=target/bench/lavapipe.json after@h100=nvidia.json

A label `BUILD@DEVICE` groups runs: runs of one build on two devices are compared frame by frame.

Only the standard library: the device machine has no package index.
"""

import argparse
import base64
import json
import os
import statistics
import struct
import subprocess
import sys
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REPORT = ROOT / "book/src/reports/runtime-performance.md"
COMPARE_FRAME = 5  # a frame after the first, whose timings include pipeline compilation


def measure(args):
    binary = Path(args.binary)
    out = Path(args.out)
    work = out.parent / (out.stem + "-frames")
    runs = []
    for size in args.sizes.split(","):
        target = work / size
        cmd = [str(binary), "render", args.scene, "--pack", args.pack, "--frames", str(args.frames),
               "--size", size, "--out", str(target)]
        if args.device:
            cmd += ["--device", args.device]
        if args.library:
            cmd += ["--materials", str(Path(args.library) / "materials"), "--includes", str(Path(args.library) / "includes")]
        subprocess.run(cmd, check=True)
        report = json.loads((target / "report.json").read_text())
        frame = target / f"frame_{COMPARE_FRAME:04d}.png"
        runs.append({
            "size": size,
            "report": report,
            # One frame per device, of the first size: enough to compare devices, small to keep.
            "frame": base64.b64encode(frame.read_bytes()).decode() if frame.exists() and not runs else None,
        })
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"scene": args.scene, "frames": args.frames, "runs": runs}, indent=1))
    print(f"wrote {out}")


def png_rgba(data):
    """Decode an 8-bit RGB or RGBA, non-interlaced PNG to (width, height, bytes)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and colour in (2, 6) and interlace == 0, "unsupported PNG"
            channels = 4 if colour == 6 else 3
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    out = bytearray()
    prev = bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        prev = line
        if channels == 3:
            for x in range(width):
                out += line[x * 3:x * 3 + 3] + b"\xff"
        else:
            out += line
    return width, height, bytes(out)


def image_difference(a_png, b_png, threshold=6):
    wa, ha, a = png_rgba(a_png)
    wb, hb, b = png_rgba(b_png)
    assert (wa, ha) == (wb, hb), "frames of different sizes"
    failing, total_abs, worst = 0, 0, 0
    for i in range(0, len(a), 4):
        d = max(abs(a[i + k] - b[i + k]) for k in range(3))
        worst = max(worst, d)
        total_abs += sum(abs(a[i + k] - b[i + k]) for k in range(3))
        failing += d > threshold
    pixels = wa * ha
    return {"failing_fraction": failing / pixels, "mean_abs": total_abs / (3 * pixels), "max": worst,
            "threshold": threshold}


# The effect a pass belongs to: `effect.pass` names, or the hand-written passes of builds from
# before effects were data.
LEGACY_EFFECT = {"ripples": "water", "shadow": "street", "main": "street", "tonemap": "tonemap"}


def effect_of(name):
    if "." in name:
        return name.split(".")[0]
    if name.startswith(("glow", "kawase")):
        return "glow"
    return LEGACY_EFFECT.get(name, name)


def load_labelled(spec):
    """`LABEL=FILE[,FILE...]`: measurement files of one build on one device (repeats)."""
    label, files = spec.split("=", 1) if "=" in spec else (Path(spec).stem, spec)
    return label, [json.loads(Path(f).read_text()) for f in files.split(",")]


def report(args):
    sets = [load_labelled(s) for s in args.inputs]
    lines = [
        "# Runtime performance",
        "",
        "Produced by `scripts/bench_runtime.py` (its docstring gives the commands): the ToyShop corner",
        "rendered by `downpour render` with a pack built for the scene. Per-pass times are GPU",
        "timestamps, the median over the frames of a run; frame time is the CPU wall time of one frame",
        "(record, submit, wait, read back), median over the frames. The first frame of each run (lavapipe",
        "compiles its pipelines then) is in the medians. Each build was measured twice in a row on the",
        "same machine; both runs are shown where they are summed.",
        "",
        "| build | scene | device | size | frames | frame (CPU ms) | GPU total (ms), run 1 / run 2 | memory (MiB) |",
        "|---|---|---|---|---:|---:|---:|---:|",
    ]
    for label, runs in sets:
        for i, run in enumerate(runs[0]["runs"]):
            r = run["report"]
            totals = " / ".join(f"{m['runs'][i]['report']['gpu_ms_total']:.2f}" for m in runs if i < len(m["runs"]))
            lines.append(f"| {label} | {r['scene']} | {r['device']} | {run['size']} | {r['frames']} | "
                         f"{r['cpu_ms_median']:.2f} | {totals} | {r['memory']['total'] / (1 << 20):.1f} |")
    # GPU time by effect, build against build, per device and size.
    effects = []
    for _, runs in sets:
        for run in runs[0]["runs"]:
            for p in run["report"]["passes"]:
                e = effect_of(p["name"])
                if e not in effects:
                    effects.append(e)
    lines += ["", "GPU milliseconds by effect (the sum of its passes' medians, first run):", "",
              "| build | device | size | " + " | ".join(effects) + " |", "|---|---|---|" + "---:|" * len(effects)]
    for label, runs in sets:
        for run in runs[0]["runs"]:
            r = run["report"]
            by = {}
            for p in r["passes"]:
                by[effect_of(p["name"])] = by.get(effect_of(p["name"]), 0.0) + p["median_ms"]
            cells = [f"{by[e]:.3f}" if e in by else "" for e in effects]
            lines.append(f"| {label} | {r['device']} | {run['size']} | " + " | ".join(cells) + " |")
    # The rain's passes against the targets: all of them together at the default counts, and the
    # simulation of the drops alone (at a million drops).
    rain_effects = args.rain_effects.split(",")
    rain_rows = []
    for label, runs in sets:
        for run in runs[0]["runs"]:
            r = run["report"]
            rain = [p for p in r["passes"] if effect_of(p["name"]) in rain_effects]
            if not rain:
                continue
            present = {effect_of(p["name"]) for p in rain}
            simulate = sum(p["median_ms"] for p in rain if p["name"] == "rain.simulate")
            total = sum(p["median_ms"] for p in rain)
            names = ", ".join(e for e in rain_effects if e in present)
            rain_rows.append(f"| {label} | {r['scene']} | {r['device']} | {run['size']} | {names} | "
                             f"{simulate:.3f} | {total:.3f} |")
    if rain_rows:
        lines += ["", "Rain passes (GPU ms, medians): the drops' simulation alone, and every pass of the rain "
                  f"effects ({', '.join(rain_effects)}) together:", "",
                  "| build | scene | device | size | effects | rain.simulate | all rain passes |",
                  "|---|---|---|---|---|---:|---:|"] + rain_rows
    # Every pass of each build at the largest size.
    for label, runs in sets:
        run = runs[0]["runs"][-1]
        r = run["report"]
        lines += ["", f"Passes of `{label}` on {r['device']} at {run['size']} (GPU ms, median; min, max):", "",
                  "| pass | median | min | max |", "|---|---:|---:|---:|"]
        for p in r["passes"]:
            lines.append(f"| {p['name']} | {p['median_ms']:.3f} | {p['min_ms']:.3f} | {p['max_ms']:.3f} |")
    # Device memory per effect, as the frame graph accounts it (builds that report it).
    for label, runs in sets:
        run = runs[0]["runs"][-1]
        r = run["report"]
        if r.get("effect_memory"):
            lines += ["", f"Device memory of each effect's live resources, `{label}` at {run['size']}:", "",
                      "| effect | bytes | MiB |", "|---|---:|---:|"]
            for e in r["effect_memory"]:
                lines.append(f"| {e['effect']} | {e['bytes']} | {e['bytes'] / (1 << 20):.2f} |")
    # The same frame on two devices: builds with the same label prefix before `@`.
    pairs = [(a, b) for a in sets for b in sets if a[0] < b[0] and a[0].split("@")[0] == b[0].split("@")[0]]
    rows = []
    if pairs:
        for (la, ra), (lb, rb) in pairs:
            for xa in ra[0]["runs"]:
                for xb in rb[0]["runs"]:
                    if xa["size"] == xb["size"] and xa["frame"] and xb["frame"]:
                        d = image_difference(base64.b64decode(xa["frame"]), base64.b64decode(xb["frame"]))
                        rows.append(f"| {la.split('@')[0]} | {xa['size']} | {xa['report']['device']} / "
                                    f"{xb['report']['device']} | {100 * d['failing_fraction']:.3f}% | "
                                    f"{d['mean_abs']:.3f} | {d['max']} |")
    if rows:
        lines += ["", "## The same frame on two devices", "",
                  f"Frame {COMPARE_FRAME} of each run, compared per pixel (largest channel difference in 8-bit "
                  "steps; a pixel fails above 6).", "",
                  "| build | size | devices | failing pixels | mean abs. difference | largest difference |",
                  "|---|---|---|---:|---:|---:|"] + rows
    lines.append("")
    notes = Path(args.notes).read_text() if args.notes and Path(args.notes).is_file() else args.notes
    REPORT.write_text("\n".join(lines) + notes)
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("measure")
    m.add_argument("--binary", default=str(ROOT / "target/release/downpour"))
    m.add_argument("--scene", default="scenes/toyshop/scene.toml")
    m.add_argument("--pack", default="target/downpour/toyshop.pack")
    m.add_argument("--sizes", default="640x360,1280x720")
    m.add_argument("--frames", type=int, default=10)
    m.add_argument("--device", default=None)
    m.add_argument("--library", default=None,
                   help="a folder holding the materials/ and includes/ the scene is checked against")
    m.add_argument("--out", required=True)
    r = sub.add_parser("report")
    r.add_argument("inputs", nargs="+", help="LABEL=FILE[,FILE]: one build on one device, its repeated runs")
    r.add_argument("--notes", default="", help="text, or a file of text, appended to the report")
    r.add_argument("--rain-effects", default="rain,rain_composite",
                   help="the effects whose passes count as rain in the rain table")
    args = ap.parse_args()
    os.chdir(ROOT)
    measure(args) if args.cmd == "measure" else report(args)


if __name__ == "__main__":
    sys.exit(main())
