#!/usr/bin/env python3
"""The arrows between libratem's folders run one way (docs/design.md, "Layout").

Every `#include "FOLDER/..."` in libratem/FOLDER2/ must name FOLDER2 itself or
a folder FOLDER2 may depend on, by the table below. A new arrow is a design
change: add it here and to the design's layout table together.

Usage: layering_test.py SOURCE_DIR
"""
import pathlib
import re
import sys

# What each folder may include, besides itself.
ALLOWED = {
    "common": set(),
    "scan": {"common"},
    "clustering": {"common", "scan"},
    "mapping": {"common"},
    "metrics": {"common"},
    "node": {"common", "scan", "clustering", "mapping", "metrics"},
    "net": {"common"},
    "peer": {"common", "scan", "clustering", "mapping", "metrics", "node", "net"},
    "persist": {"common", "scan", "clustering", "mapping", "metrics", "node"},
    "io": {"common", "scan"},
    "config": {"common", "scan", "clustering", "mapping"},
    # The simulator and the world, each with its config binding (which links
    # config, so that config never links them).
    "sim": {"common", "scan", "clustering", "mapping", "metrics", "node", "config", "world"},
    "world": {"common", "scan", "config"},
}

# Arrows that run the wrong way today, each (file, folder it includes). The
# test fails when one of them is gone too, so that this list stays true.
KNOWN = {
    # SampleStream carries each modality's beam geometry, a scan type.
    ("common/samples.h", "scan"),
    # A bag's scans are split to the wire's fragment limit, net::kMaxScanValues.
    ("io/rosbag_scans.cc", "net"),
}

INCLUDE = re.compile(r'^\s*#\s*include\s+"([a-z_]+)/')


def main() -> int:
    root = pathlib.Path(sys.argv[1]) / "libratem"
    folders = sorted(p.name for p in root.iterdir() if p.is_dir())
    problems = []
    unknown = [f for f in folders if f not in ALLOWED]
    for f in unknown:
        problems.append(f"libratem/{f}/ is not in the layering table")
    seen = set()
    for folder in folders:
        for path in sorted((root / folder).glob("*")):
            if path.suffix not in (".h", ".cc"):
                continue
            name = f"{folder}/{path.name}"
            for line_no, line in enumerate(path.read_text().splitlines(), 1):
                m = INCLUDE.match(line)
                if not m or m.group(1) == folder or m.group(1) not in folders:
                    continue
                target = m.group(1)
                if (name, target) in KNOWN:
                    seen.add((name, target))
                elif target not in ALLOWED.get(folder, set()):
                    problems.append(f"libratem/{name}:{line_no}: {folder} -> {target} "
                                    f"is not an allowed arrow")
    for name, target in sorted(KNOWN - seen):
        problems.append(f"libratem/{name} no longer includes {target}/: drop it from KNOWN")
    for p in problems:
        print(p)
    if not problems:
        print(f"layering: {len(folders)} folders, every arrow allowed")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
