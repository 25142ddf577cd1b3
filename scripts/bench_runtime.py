#!/usr/bin/env python3
"""Runtime-performance benchmark: writes book/src/reports/runtime-performance.md.

Two steps, so that the GPU figures can be taken on another machine:

  measure   render the ToyShop scene at each size with `downpour render`, keep each size's
            report.json and one frame, and write them to a JSON file;
  report    combine one or more measurement files into the report, with the image difference
            between the frames that two devices rendered at the same size.

  python3 scripts/bench_runtime.py measure --sizes 640x360,1280x720 --out target/bench/lavapipe.json
  python3 scripts/bench_runtime.py measure --sizes 640x360,1920x1080 --device 0 --out nvidia.json
  python3 scripts/bench_runtime.py report target/bench/lavapipe.json book/src/reports/data/nvidia.json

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
        subprocess.run(cmd, check=True)
        report = json.loads((target / "report.json").read_text())
        frame = target / f"frame_{COMPARE_FRAME:04d}.png"
        runs.append({
            "size": size,
            "report": report,
            "frame": base64.b64encode(frame.read_bytes()).decode() if frame.exists() else None,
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


def report(args):
    measurements = [json.loads(Path(p).read_text()) for p in args.inputs]
    lines = [
        "# Runtime performance",
        "",
        "Produced by `scripts/bench_runtime.py` (its docstring gives the commands): the ToyShop corner",
        f"(`{measurements[0]['scene']}`) rendered by `downpour render` with a pack built for the scene.",
        "Per-pass times are GPU timestamps, the median over the frames of a run; frame time is the",
        "CPU wall time of one frame (record, submit, wait, read back), median over the frames. The",
        "first frame of each run (lavapipe compiles its pipelines then) is in the medians but not",
        "in the typical frame.",
        "",
    ]
    pass_names = []
    for m in measurements:
        for run in m["runs"]:
            for p in run["report"]["passes"]:
                if p["name"] not in pass_names:
                    pass_names.append(p["name"])
    header = "| device | size | frames | frame (CPU ms) | GPU total (ms) | " + " | ".join(pass_names) + " | memory (MiB) |"
    lines += [header, "|" + "---|" * (6 + len(pass_names))]
    for m in measurements:
        for run in m["runs"]:
            r = run["report"]
            passes = {p["name"]: p["median_ms"] for p in r["passes"]}
            cells = [f"{passes[n]:.2f}" if n in passes else "" for n in pass_names]
            mem = r["memory"]["total"] / (1 << 20)
            lines.append(f"| {r['device']} | {run['size']} | {r['frames']} | {r['cpu_ms_median']:.2f} | "
                         f"{r['gpu_ms_total']:.2f} | " + " | ".join(cells) + f" | {mem:.1f} |")
    lines += ["", "Device memory by category (MiB), against the chapter's 256 MB budget:", "",
              "| device | size | render targets | textures | buffers | total | within budget |",
              "|---|---|---:|---:|---:|---:|---|"]
    for m in measurements:
        for run in m["runs"]:
            r = run["report"]
            mem = r["memory"]
            mib = lambda k: mem[k] / (1 << 20)
            lines.append(f"| {r['device']} | {run['size']} | {mib('render_targets'):.2f} | {mib('textures'):.2f} | "
                         f"{mib('buffers'):.2f} | {mib('total'):.2f} | {mem['within_budget']} |")
    # The image difference of the same frame on two devices.
    if len(measurements) >= 2:
        lines += ["", f"## The same frame on two devices", "",
                  f"Frame {COMPARE_FRAME} of each run, compared per pixel (largest channel difference in 8-bit "
                  "steps; the golden tests fail a pixel above 6 and a render above 0.5% failing pixels).", "",
                  "| size | devices | failing pixels | mean abs. difference | largest difference |",
                  "|---|---|---:|---:|---:|"]
        a, b = measurements[0], measurements[1]
        for ra in a["runs"]:
            for rb in b["runs"]:
                if ra["size"] == rb["size"] and ra["frame"] and rb["frame"]:
                    d = image_difference(base64.b64decode(ra["frame"]), base64.b64decode(rb["frame"]))
                    lines.append(f"| {ra['size']} | {ra['report']['device']} / {rb['report']['device']} | "
                                 f"{100 * d['failing_fraction']:.3f}% | {d['mean_abs']:.3f} | {d['max']} |")
    lines.append("")
    REPORT.write_text("\n".join(lines) + args.notes)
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
    m.add_argument("--out", required=True)
    r = sub.add_parser("report")
    r.add_argument("inputs", nargs="+")
    r.add_argument("--notes", default="")
    args = ap.parse_args()
    os.chdir(ROOT)
    measure(args) if args.cmd == "measure" else report(args)


if __name__ == "__main__":
    sys.exit(main())
