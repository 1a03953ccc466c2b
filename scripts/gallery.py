#!/usr/bin/env python3
"""Renders the figure gallery of GUIDE.md from a `dfacs reproduce` folder.

Usage: gallery.py REPRODUCE_DIR

REPRODUCE_DIR is the folder of a full `dfacs reproduce` on the embedded
scenario (`cargo run --release -- reproduce --out REPRODUCE_DIR`). Each
figure of FIGURES is rendered to docs/gallery/<name>.png (rsvg-convert,
from Debian's librsvg2-bin, installed with apt-get when missing and this
runs as root), docs/gallery/manifest.tsv records the FNV-1a 64 hash of each
source SVG, and GUIDE.md's gallery (between its `<!-- gallery -->` marks)
is rewritten. tests/guide.rs checks, on its own full reproduce run, that
every SVG still hashes to the manifest's value (figures are the same bytes
for the same code and scenario), so a change to a figure fails CI until
this script is run again.
"""

import os
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GALLERY = os.path.join(ROOT, "docs", "gallery")
WIDTH_PX = 720

# (source SVG in the reproduce folder, what it shows), in the guide's order.
FIGURES = [
    (
        "force-injection/asd_F_y1.svg",
        "E1: F_y1 in the three schemes with the S/C force sines injected; their "
        "lines show in the simple scheme only.",
    ),
    (
        "torque-injection/asd_N_y2.svg",
        "E2: N_y2 with S/C torque sines; the lines show in the simple scheme only.",
    ),
    (
        "guidance/time_F_y1.svg",
        "E3: F_y1 band-passed to the guidance lines, with the exact steady-state "
        "response dashed over it: the 0.3 mHz oscillation, equal in every scheme.",
    ),
    (
        "control-performance/asd_y1.svg",
        "E4: TM1-to-S/C jitter y1, the same in both schemes (the drag-free loop "
        "does not depend on the suspension scheme).",
    ),
    (
        "jitter-requirement/jitter_Z.svg",
        "E5: TM1-to-S/C jitter along z, exact budgets and time-domain ASDs, "
        "nominal and degraded thrust noise, against the requirement stand-in.",
    ),
    (
        "crosstalk/tm1.svg",
        "E6: jitter-induced cross-talk on TM1 over the acceleration requirement, "
        "per coefficient in the simple scheme; the optimal scheme is at rounding.",
    ),
    (
        "crosstalk/tm1_closed_loop.svg",
        "E6: the same cross-talk in the closed loop, all noise and thrust noise "
        "alone, C_xz and C_xphi.",
    ),
    (
        "estimator-run/asd_tm1.svg",
        "E7: the TM1 acceleration estimate's ASD breakdown against the requirement.",
    ),
    (
        "estimator-run/timeseries_tm1.svg",
        "E7: the estimate beside the true injected acceleration, low-passed.",
    ),
    (
        "campaign/hist_isolation_residual.svg",
        "Campaign: E8's isolation residual over dispersed opening angles and "
        "cross-talk, in %, with the check's 2.5 % bound.",
    ),
    (
        "campaign/hist_crosstalk_tm1_at_30_mhz.svg",
        "Campaign: the simple scheme's TM1 cross-talk at 30 mHz over the "
        "requirement, in %, with the paper's ~10 % and the check's bounds.",
    ),
    (
        "campaign-e7/hist_estimator_tm1_tracking_limit_hz.svg",
        "E7 campaign: the estimator's tracking limit over 16 noise realisations, "
        "with the paper's 0.6 mHz.",
    ),
    (
        "campaign-e7/asd_bands_tm1_estimate.svg",
        "E7 campaign: percentile bands of the estimate's ASD over realisations.",
    ),
]


def fnv1a64(data):
    """The FNV-1a 64-bit hash of `data` (a staleness fingerprint, not a MAC)."""
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def png_name(source):
    return source.replace("/", "__").removesuffix(".svg") + ".png"


def renderer():
    found = shutil.which("rsvg-convert")
    if found:
        return found
    if os.geteuid() == 0 and shutil.which("apt-get"):
        subprocess.run(["apt-get", "install", "-y", "librsvg2-bin"], check=False,
                       capture_output=True)
        if not shutil.which("rsvg-convert"):
            subprocess.run(["apt-get", "update"], check=False, capture_output=True)
            subprocess.run(["apt-get", "install", "-y", "librsvg2-bin"], check=True,
                           capture_output=True)
        found = shutil.which("rsvg-convert")
    if not found:
        sys.exit("gallery: rsvg-convert not found (Debian: apt-get install librsvg2-bin)")
    return found


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    source_dir = sys.argv[1]
    rsvg = renderer()
    os.makedirs(GALLERY, exist_ok=True)
    manifest = ["# png\tsource svg (in a dfacs reproduce folder)\tfnv1a64 of the svg"]
    section = ["<!-- gallery -->", ""]
    for source, caption in FIGURES:
        svg = os.path.join(source_dir, source)
        with open(svg, "rb") as f:
            digest = fnv1a64(f.read())
        png = png_name(source)
        subprocess.run([rsvg, "-w", str(WIDTH_PX), svg, "-o", os.path.join(GALLERY, png)],
                       check=True)
        manifest.append(f"{png}\t{source}\t{digest:016x}")
        section += [f"![{source}](docs/gallery/{png})", "", f"`{source}`: {caption}", ""]
    section.append("<!-- /gallery -->")
    keep = {png_name(s) for s, _ in FIGURES}
    for old in os.listdir(GALLERY):
        if old.endswith(".png") and old not in keep:
            os.remove(os.path.join(GALLERY, old))
    with open(os.path.join(GALLERY, "manifest.tsv"), "w", encoding="utf-8") as f:
        f.write("\n".join(manifest) + "\n")
    guide_path = os.path.join(ROOT, "GUIDE.md")
    with open(guide_path, encoding="utf-8") as f:
        guide = f.read()
    start, end = guide.find("<!-- gallery -->"), guide.find("<!-- /gallery -->")
    if start < 0 or end < start:
        sys.exit("gallery: GUIDE.md has no <!-- gallery --> ... <!-- /gallery --> section")
    guide = guide[:start] + "\n".join(section) + guide[end + len("<!-- /gallery -->"):]
    with open(guide_path, "w", encoding="utf-8") as f:
        f.write(guide)
    print(f"gallery: {len(FIGURES)} figures rendered into {GALLERY}")


if __name__ == "__main__":
    main()
