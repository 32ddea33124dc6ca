#!/usr/bin/env python3
"""Draws docs/architecture/layers.svg: the library's top-level modules as layers, with an arrow
for every module that imports another, read from the `use crate::…` paths of src/ (test code
left out). The same rules are checked by src/architecture_tests.rs; this draws them.

Usage: python3 docs/architecture/draw.py   (from the repository root; writes the SVG beside it)
"""
import os
import re
from collections import defaultdict

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
SRC = os.path.join(ROOT, "src")
# Lowest layer first, as in src/architecture_tests.rs; placed in rows (one row per layer band).
ROWS = [
    ["signal"],
    ["model", "drivetrain"],
    ["analysis", "daq"],
    ["diagnostics", "input"],
    ["alarm"],
    ["stream"],
    ["record", "rig"],
    ["twin"],
    ["plot"],
    ["cli"],
]
ROLE = {
    "signal": "multichannel signals",
    "model": "8-DOF gear pair",
    "drivetrain": "gearbox kinematics",
    "analysis": "sections, spectra, chaos",
    "daq": "sensor model",
    "diagnostics": "pure signal processing",
    "input": "CSV / MAT / WAV / TDMS",
    "alarm": "ISA-18.2 alarms",
    "stream": "keys, messages, Zenoh",
    "record": "MCAP",
    "rig": "simulated DAQ",
    "twin": "asset pipelines, node",
    "plot": "figures",
    "cli": "geartwin binary",
}


def rust_files():
    """Every `.rs` file under src/: (its folder, its name, its normalised path)."""
    for dirpath, _, files in os.walk(SRC):
        for f in files:
            if f.endswith(".rs"):
                yield dirpath, f, os.path.normpath(os.path.join(dirpath, f))


def test_only_files():
    """Files of modules declared `#[cfg(test)] mod x;` (and `tests.rs`, `*_tests.rs`)."""
    out = set()
    for dirpath, f, path in rust_files():
        if f == "tests.rs" or f.endswith("_tests.rs"):
            out.add(path)
        text = open(path, encoding="utf-8").read()
        here = dirpath if f in ("mod.rs", "lib.rs") else os.path.join(dirpath, f[:-3])
        for m in re.finditer(r"#\[cfg\(test\)\]\s*mod (\w+);", text):
            out.add(os.path.normpath(os.path.join(here, m.group(1) + ".rs")))
            out.add(os.path.normpath(os.path.join(here, m.group(1), "mod.rs")))
    return out


def top_level_imports():
    deps = defaultdict(set)
    tests = test_only_files()
    for _, _, path in rust_files():
        if path in tests:
            continue
        top = os.path.relpath(path, SRC).split(os.sep)[0].removesuffix(".rs")
        if top in ("lib", "main", "architecture_tests"):
            continue
        text = open(path, encoding="utf-8").read().split("#[cfg(test)]\nmod tests {")[0]
        text = re.sub(r"//.*", "", text)
        pattern = r"\bgeartwin::([a-z_]+)" if top == "cli" else r"\bcrate::([a-z_]+)"
        for m in re.finditer(pattern, text):
            target = m.group(1)
            if target != top and target in ROLE:
                deps[top].add(target)
    return deps


def draw(deps):
    box_w, box_h, gap_x, gap_y, margin = 190, 50, 40, 46, 30
    width = 2 * margin + 2 * box_w + gap_x + 220
    height = 2 * margin + len(ROWS) * box_h + (len(ROWS) - 1) * gap_y
    pos = {}
    for r, row in enumerate(reversed(ROWS)):
        y = margin + r * (box_h + gap_y)
        for c, name in enumerate(row):
            x = margin + c * (box_w + gap_x) + (0 if len(row) == 2 else (box_w + gap_x) / 2)
            pos[name] = (x, y)
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'font-family="DejaVu Sans, sans-serif" font-size="13">',
        '<defs><marker id="a" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" '
        'markerHeight="7" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" '
        'fill="#555"/></marker></defs>',
        f'<rect width="{width}" height="{height}" fill="white"/>',
    ]
    for src, targets in sorted(deps.items()):
        if src not in pos:
            continue
        sx, sy = pos[src]
        for t in sorted(targets):
            tx, ty = pos[t]
            x1, y1 = sx + box_w / 2, sy + box_h
            x2, y2 = tx + box_w / 2, ty
            if ty <= sy:  # an import upwards would break the layering: drawn red
                colour = "#c00"
            else:
                colour = "#888"
            out.append(
                f'<line x1="{x1:.0f}" y1="{y1:.0f}" x2="{x2:.0f}" y2="{y2:.0f}" '
                f'stroke="{colour}" stroke-width="1" marker-end="url(#a)" opacity="0.7"/>'
            )
    for name, (x, y) in pos.items():
        fill = "#eef4fb" if name not in ("cli",) else "#f5f5f5"
        out.append(
            f'<rect x="{x:.0f}" y="{y:.0f}" width="{box_w}" height="{box_h}" rx="6" '
            f'fill="{fill}" stroke="#36c"/>'
        )
        out.append(
            f'<text x="{x + box_w / 2:.0f}" y="{y + 21:.0f}" text-anchor="middle" '
            f'font-weight="bold">{name}</text>'
        )
        out.append(
            f'<text x="{x + box_w / 2:.0f}" y="{y + 39:.0f}" text-anchor="middle" '
            f'fill="#444" font-size="11">{ROLE[name]}</text>'
        )
    lx = margin + 2 * box_w + gap_x + 30
    out.append(f'<text x="{lx}" y="{margin + 14}" font-weight="bold">geartwin layers</text>')
    for k, line in enumerate([
        "An arrow: the upper module",
        "imports from the lower one.",
        "Imports go downwards only",
        "(src/architecture_tests.rs).",
        "Generated by",
        "docs/architecture/draw.py",
    ]):
        out.append(f'<text x="{lx}" y="{margin + 40 + 18 * k}" fill="#444">{line}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    svg = draw(top_level_imports())
    target = os.path.join(os.path.dirname(__file__), "layers.svg")
    with open(target, "w", encoding="utf-8") as f:
        f.write(svg)
    print(f"wrote {os.path.relpath(target, ROOT)}")
