#!/usr/bin/env python3
"""Bounds that the events of a run set, read from a ratem-sim --trace file.

Not part of the test tiers; the figures are quoted in docs/results.md (section 6).
Needs only python3 (Debian package python3).

  scripts/bounds.py context TRACE.csv [--warmup N]
      Next-event predictors that read the event sequence and its timing, each backing
      off to shorter contexts, scored as ratem-sim scores Markov (after N events, 100 by
      default; every scored event counts, one without a guess is a miss): first and
      second order Markov, and the current event with the log-binned interval that led
      to it (bins x1.5, x2, x3), alone or with the previous event. Prints each one's
      accuracy and its ratio to first-order Markov.

  scripts/bounds.py aliasing TRACE.csv [--warmup N]
      Needs a trace with poses (ratem-sim --samples F --poses P, or --carmen). Per
      modality, of the recognised events (after N, 300 by default), the share whose
      receptor's last 20 earlier activations lie within 1, 2, 3 and 8 m (median); and
      precision / recall when a recognition counts only after k = 1, 2, 3 recognised
      events in a row (LocalisationScore's definitions); and how many of the
      recognitions are right after a right one, a wrong one, and an event not recognised
      (whether wrong recognitions start anew or run on along a chain).

  scripts/bounds.py misses TRACE.csv [--warmup N]
      Per modality, where the scored predictions (after N events, 300 by default) went:
      hits; the right event but another receptor; and the misses split by what the
      past of the sequence knew: the next event had never come, the transition from
      the current event to it had never come, or it had (and whether a first-order
      Markov predictor named it). The first two kinds no predictor that names what
      the sequence has shown can get.

  scripts/bounds.py symmetry TRACE.csv [--warmup N]
      Needs a trace of a ratem-world run with poses. Per modality, of the recognised
      events (after N, 300 by default) whose receptor's last 20 earlier activations lie
      more than 1 m away (median), how many lie within 1.5 m of the image of where the
      robot is under maps of ratem-world's 20 m x 12 m plan: the mirror across x = 10
      (rooms A and B), across y = 6, the rotation by 180 degrees about (10, 6), shifts
      by 10 m, and mirrors across x = 6 and x = 16 as controls (docs/design.md 3h).

  scripts/bounds.py fusion TRACE.csv [--warmup N] [--poses POSES.csv]
      Needs a trace with poses and the external modality (ratem-sim --samples F
      --poses P of a ratem-world run). What the external sensor, or the robot's true
      position itself, could add to each internal sensor's next-event prediction while
      the robot is in the external sensor's range (the rows whose in_external_range is
      1, after N events, 300 by default): first-order Markov on the current event (and,
      for the receptor-exact figure, on the current winner), against the same keyed
      also by the external's last event (if it came within the last 2 s) or by the
      robot's position on a 0.5 m and a 0.25 m grid, each backing off to first order
      where its key had not come before; with --poses (ratem-world's poses.csv), also
      by the full pose: the 0.5 m grid and the heading in 8 sectors. Every scored event
      counts; one without a guess is a miss. What such a predictor gains bounds what a
      fusion rule could add on these events (docs/design.md 3d).

  scripts/bounds.py confidence TRACE.csv [--warmup N]
      Per modality, the scored predictions (after N events, 300 by default) against the
      confidence a result published with each (the trace's confidence column,
      docs/design.md 3i): by bins of confidence, how many and how often right; the
      calibration error (the bins' |confidence - share right|, weighted by their
      predictions); and hits/pred when a robot keeps only the most confident
      predictions, at a coverage (kept predictions over scored events) of 0.6, 0.5 and
      0.3, ties kept together. Beside it, what a first- and a fourth-order Markov
      predictor of the events gets when it keeps its own most confident guesses at the
      same coverages (abstaining_markov): a bound that the events set on hits/pred at a
      coverage, since naming the event is easier than naming its receptor.

Example (the tuning logs, then ratem-world seed 1):
  build/daemons/ratem-sim --carmen tests/data/radish-intel-corrected.log.gz --warmup 100 \\
      --json --trace /tmp/intel.csv >/dev/null && scripts/bounds.py context /tmp/intel.csv
  build/daemons/ratem-world --seed 1 --duration 3600 --csv /tmp/w1
  build/daemons/ratem-sim --samples /tmp/w1/samples.csv --poses /tmp/w1/poses.csv \\
      --clustering.hysteresis=0.8 --warmup 300 --json --trace /tmp/w1.csv >/dev/null
  scripts/bounds.py aliasing /tmp/w1.csv
  scripts/bounds.py misses /tmp/w1.csv
  scripts/bounds.py confidence /tmp/w1.csv
"""
import argparse
import bisect
import collections
import csv
import math
import sys


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def most_frequent(successors):
    """The most frequent successor; ties to the smaller event, as MarkovBaseline."""
    return max(successors.items(), key=lambda kv: (kv[1], -kv[0]))[0]


KEEP_EARLIER = 20  # a receptor's earlier activations scored against, as LocalisationScore


def median_earlier(earlier, x, y):
    """(distance, (px, py)): the earlier activation at the median distance from (x, y)."""
    d = sorted((math.hypot(x - px, y - py), (px, py)) for px, py in earlier)
    return d[len(d) // 2]


def remember(earlier, x, y):
    earlier.append((x, y))
    del earlier[:-KEEP_EARLIER]


def context_bounds(rows, warmup):
    for modality in sorted({r["modality"] for r in rows}):
        mine = [r for r in rows if r["modality"] == modality]
        ev = [int(r["event"]) for r in mine]
        ts = [float(r["t"]) for r in mine]

        def score(contexts_of):
            counts = collections.defaultdict(collections.Counter)
            hits = scored = 0
            for i, e in enumerate(ev):
                contexts = contexts_of(i) if i > 0 else []
                guess = None
                for c in contexts:
                    if counts[c]:
                        guess = most_frequent(counts[c])
                        break
                if i >= warmup:
                    scored += 1
                    hits += guess == e
                for c in contexts:
                    counts[c][e] += 1
            return hits / scored if scored else 0.0

        def interval_bin(i, width):  # the interval that led to event i - 1
            return math.floor(math.log(max(ts[i - 1] - ts[i - 2], 1e-3)) / math.log(width))

        predictors = [("markov-1", lambda i: [(ev[i - 1],)]),
                      ("markov-2", lambda i: ([(ev[i - 2], ev[i - 1])] if i > 1 else []) +
                       [(ev[i - 1],)])]
        for w in (1.5, 2.0, 3.0):
            predictors.append((f"event+interval x{w:g}", lambda i, w=w: (
                [(ev[i - 1], interval_bin(i, w))] if i > 1 else []) + [(ev[i - 1],)]))
            predictors.append((f"2 events+interval x{w:g}", lambda i, w=w: (
                [(ev[i - 2], ev[i - 1], interval_bin(i, w)), (ev[i - 2], ev[i - 1])]
                if i > 1 else []) + [(ev[i - 1],)]))
        markov = score(predictors[0][1])
        print(f"{modality}: {len(ev) - min(warmup, len(ev))} scored events")
        for name, contexts_of in predictors:
            acc = score(contexts_of)
            ratio = f"{acc / markov:.2f}x" if markov > 0 else "-"
            print(f"  {name:26s} {acc:.3f}  ({ratio} markov-1)")


def aliasing_bounds(rows, warmup):
    if not rows or rows[0].get("x") is None:
        sys.exit("bounds.py: the trace has no x, y columns (run ratem-sim with poses)")
    for modality in sorted({r["modality"] for r in rows}):
        mine = [r for r in rows if r["modality"] == modality and r["x"] != ""]
        medians = []
        chained = {}
        # k = 0: recognitions by what the event before was (a right or a wrong
        # recognition, or none): whether the wrong ones start or run on.
        after = collections.defaultdict(lambda: [0, 0])
        for k in (0, 1, 2, 3):
            before = "none"
            seen = collections.defaultdict(list)
            grid = collections.defaultdict(list)
            run = recognised = right = revisits = revisits_recognised = 0
            for n, r in enumerate(mine, 1):
                x, y, t = float(r["x"]), float(r["y"]), float(r["t"])
                scored = n > warmup
                raw = r["recognised"] == "1"
                rec = raw and run >= k
                run = run + 1 if raw else 0
                gx, gy = math.floor(x), math.floor(y)
                revisit = any(pt <= t - 30 and math.hypot(x - px, y - py) <= 1.0
                              for dx in (-1, 0, 1) for dy in (-1, 0, 1)
                              for px, py, pt in grid[(gx + dx, gy + dy)])
                earlier = seen[r["winner"]]
                median = median_earlier(earlier, x, y)[0] if rec and earlier else None
                if scored:
                    if revisit:
                        revisits += 1
                        revisits_recognised += rec
                    if median is not None:
                        recognised += 1
                        right += median <= 1.0
                        if k == 0:
                            medians.append(median)
                            after[before][0] += 1
                            after[before][1] += median <= 1.0
                if k == 0:
                    before = ("unjudged" if median is None else
                              "right" if median <= 1.0 else "wrong") if rec else "none"
                remember(earlier, x, y)
                cell = grid[(gx, gy)]
                if not any(math.hypot(x - px, y - py) <= 0.25 for px, py, _ in cell):
                    cell.append((x, y, t))
            chained[k] = (right / recognised if recognised else 0.0,
                          revisits_recognised / revisits if revisits else 0.0)
        shares = " ".join(f"{m:g} m {sum(v <= m for v in medians) / len(medians):.3f}"
                          for m in (1, 2, 3, 8)) if medians else "-"
        print(f"{modality}: {len(medians)} recognitions; within {shares}")
        for k, (p, rc) in chained.items():
            print(f"  after {k} recognised in a row: precision {p:.3f}, recall {rc:.3f}")
        for kind, text in (("right", "a right recognition"), ("wrong", "a wrong recognition"),
                           ("none", "an event not recognised"),
                           ("unjudged", "a recognition without earlier activations")):
            n, ok = after[kind]
            if n:
                print(f"  after {text}: {ok} of {n} right ({ok / n:.3f})")


def misses(rows, warmup):
    for modality in sorted({r["modality"] for r in rows}):
        mine = [r for r in rows if r["modality"] == modality]
        seen, transitions = set(), set()
        successors = collections.defaultdict(collections.Counter)
        kinds = collections.Counter()
        for i in range(1, len(mine)):
            prev, cur = int(mine[i - 1]["event"]), int(mine[i]["event"])
            r = mine[i]
            if i >= warmup and r["predicted"] == "1":
                if r["hit"] == "1":
                    kind = "hit"
                elif int(r["predicted_event"]) == cur:
                    kind = "right event, another receptor"
                elif cur not in seen:
                    kind = "miss: the next event had never come"
                elif (prev, cur) not in transitions:
                    kind = "miss: this transition had never come"
                else:
                    markov = most_frequent(successors[prev])
                    kind = ("miss: known transition, Markov names it" if markov == cur else
                            "miss: known transition, Markov misses too")
                kinds[kind] += 1
            seen.update((prev, cur))
            transitions.add((prev, cur))
            successors[prev][cur] += 1
        total = sum(kinds.values())
        print(f"{modality}: {total} scored predictions")
        for kind in ("hit", "right event, another receptor", "miss: the next event had never come",
                     "miss: this transition had never come",
                     "miss: known transition, Markov names it",
                     "miss: known transition, Markov misses too"):
            print(f"  {kind}: {kinds[kind]} ({kinds[kind] / total if total else 0.0:.3f})")


def confidence_bounds(rows, warmup):
    for modality in sorted({r["modality"] for r in rows}):
        scored = [r for r in rows if r["modality"] == modality][warmup:]
        kept = sorted(((float(r["confidence"]), r["hit"] == "1") for r in scored
                       if r["predicted"] == "1"), reverse=True)
        print(f"{modality}: {len(kept)} scored predictions over {len(scored)} scored events")
        if not kept:
            continue
        bins = collections.defaultdict(list)
        for c, hit in kept:
            bins[min(int(c * 10), 9)].append((c, hit))
        error = 0.0
        for b in sorted(bins):
            mine = bins[b]
            mean = sum(c for c, _ in mine) / len(mine)
            right = sum(hit for _, hit in mine) / len(mine)
            error += abs(mean - right) * len(mine)
            print(f"  confidence {b / 10:.1f}-{(b + 1) / 10:.1f}: {len(mine):6d} predictions, "
                  f"mean {mean:.3f}, right {right:.3f}")
        print(f"  calibration error {error / len(kept):.3f}; all: hits/pred "
              f"{sum(hit for _, hit in kept) / len(kept):.3f} at coverage "
              f"{len(kept) / len(scored):.3f}")
        for coverage in (0.6, 0.5, 0.3):
            k = int(coverage * len(scored))
            if k == 0 or k > len(kept):
                print(f"  the most confident at coverage {coverage}: -")
                continue
            threshold = kept[k - 1][0]
            top = [hit for c, hit in kept if c >= threshold]
            print(f"  the most confident at coverage {coverage}: confidence >= {threshold:.3f}, "
                  f"hits/pred {sum(top) / len(top):.3f} at coverage {len(top) / len(scored):.3f}")
        events = [int(r["event"]) for r in rows if r["modality"] == modality]
        for order in (1, 4):
            guesses = abstaining_markov(events, order, warmup)
            for coverage in (0.6, 0.5, 0.3):
                k = int(coverage * len(scored))
                top = guesses[:k] if 0 < k <= len(guesses) else []
                figure = (f"hits/pred {sum(top) / len(top):.3f} at coverage {len(top) / len(scored):.3f}"
                          if top else "-")
                print(f"  markov-{order} keeping its most confident at coverage {coverage}: {figure}")


def abstaining_markov(events, order, warmup):
    """A Markov predictor of the last ORDER events (backing off to fewer where a context is
    new) that, like a robot keeping the most confident results, may abstain: its guesses at
    the scored events (after WARMUP), each as a hit flag, most confident first. Its
    confidence is the best successor's count over the context's count + 1, ties to the more
    practised context, then to the earlier event. Event-level, so at least as lenient as
    hits/pred, which names the receptor."""
    counts = collections.defaultdict(collections.Counter)
    guesses = []
    for i, e in enumerate(events):
        contexts = [tuple(events[i - k:i]) for k in range(min(order, i), 0, -1)]
        if i >= warmup:
            for c in contexts:
                if counts[c]:
                    total = sum(counts[c].values())
                    best = most_frequent(counts[c])
                    guesses.append((-counts[c][best] / (total + 1), -total, i, best == e))
                    break
        for c in contexts:
            counts[c][e] += 1
    return [hit for *_, hit in sorted(guesses)]


def symmetry_bounds(rows, warmup):
    if not rows or rows[0].get("x") is None:
        sys.exit("bounds.py: the trace has no x, y columns (run ratem-sim with poses)")
    maps = {
        "mirror across x = 10": lambda x, y: (20 - x, y),
        "mirror across y = 6": lambda x, y: (x, 12 - y),
        "rotation by 180 degrees about (10, 6)": lambda x, y: (20 - x, 12 - y),
        "shift by +10 m in x": lambda x, y: (x + 10, y),
        "shift by -10 m in x": lambda x, y: (x - 10, y),
        "mirror across x = 6": lambda x, y: (12 - x, y),
        "mirror across x = 16": lambda x, y: (32 - x, y),
    }
    for modality in sorted({r["modality"] for r in rows}):
        mine = [r for r in rows if r["modality"] == modality and r["x"] != ""]
        seen = collections.defaultdict(list)
        recognised = 0
        wrong = []  # (x, y, the earlier activation at the median distance)
        for n, r in enumerate(mine, 1):
            x, y = float(r["x"]), float(r["y"])
            earlier = seen[r["winner"]]
            if n > warmup and r["recognised"] == "1" and earlier:
                recognised += 1
                median, (px, py) = median_earlier(earlier, x, y)
                if median > 1.0:
                    wrong.append((x, y, px, py))
            remember(earlier, x, y)
        print(f"{modality}: {recognised} recognitions, {len(wrong)} more than 1 m off (median)")
        for name, image in maps.items():
            near = sum(math.hypot(image(x, y)[0] - px, image(x, y)[1] - py) <= 1.5
                       for x, y, px, py in wrong)
            print(f"  within 1.5 m of the {name}: {near}")


def headings(path):
    """Per modality, the sample times and headings of a ratem-world poses.csv."""
    times, thetas = collections.defaultdict(list), collections.defaultdict(list)
    for r in read(path):
        times[r["modality"]].append(float(r["t"]))
        thetas[r["modality"]].append(float(r["theta"]))
    return times, thetas


def fusion_bounds(rows, warmup, poses=None):
    if not rows or rows[0].get("in_external_range") is None:
        sys.exit("bounds.py: the trace has no in_external_range column (run ratem-sim with poses)")
    external = [(float(r["t"]), int(r["event"])) for r in rows if r["modality"] == "external"]
    if not external:
        sys.exit("bounds.py: the trace has no external modality")
    for modality in sorted({r["modality"] for r in rows} - {"external"}):
        mine = [r for r in rows if r["modality"] == modality and r["x"] != ""]
        for column in ("event", "winner"):
            keys = {
                "first order": lambda r, e: (),
                "+ external's last event (2 s)": lambda r, e: (e,),
                "+ position, 0.5 m grid": lambda r, e: (math.floor(float(r["x"]) / 0.5),
                                                        math.floor(float(r["y"]) / 0.5)),
                "+ position, 0.25 m grid": lambda r, e: (math.floor(float(r["x"]) / 0.25),
                                                         math.floor(float(r["y"]) / 0.25)),
            }
            if poses is not None:
                times, thetas = poses[0][modality], poses[1][modality]

                def sector(r):
                    # The pose of the sample the event came at (the first at or after t).
                    i = min(bisect.bisect_left(times, float(r["t"]) - 1e-6), len(times) - 1)
                    return math.floor((thetas[i] + math.pi) / (math.pi / 4)) % 8

                keys["+ pose, 0.5 m grid and 8 headings"] = lambda r, e: (
                    math.floor(float(r["x"]) / 0.5), math.floor(float(r["y"]) / 0.5), sector(r))
            tables = {name: collections.defaultdict(collections.Counter) for name in keys}
            first = tables["first order"]
            hits = collections.Counter()
            scored = 0
            k = 0  # external events up to the current row
            for i in range(1, len(mine)):
                prev, r = mine[i - 1], mine[i]
                t_prev = float(prev["t"])
                while k < len(external) and external[k][0] <= t_prev:
                    k += 1
                ext = external[k - 1][1] if k > 0 and t_prev - external[k - 1][0] <= 2.0 else -1
                cur, nxt = int(prev[column]), int(r[column])
                count = i >= warmup and r["in_external_range"] == "1"
                scored += count
                contexts = {name: (cur,) + key(prev, ext) for name, key in keys.items()}
                for name, context in contexts.items():  # every guess before any learning
                    successors = tables[name].get(context) or first.get((cur,))
                    if count and successors and most_frequent(successors) == nxt:
                        hits[name] += 1
                for name, context in contexts.items():
                    tables[name][context][nxt] += 1
            base = hits["first order"]
            print(f"{modality} ({column}): {scored} scored events in range")
            for name in keys:
                ratio = f"{hits[name] / base:.3f}x" if base else "-"
                share = hits[name] / scored if scored else 0.0
                gain = 100 * (hits[name] - base) / max(scored, 1)
                print(f"  {name}: {share:.3f} ({ratio}, {gain:+.1f} points)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("what", choices=["context", "aliasing", "misses", "fusion", "symmetry",
                                           "confidence"])
    parser.add_argument("trace")
    parser.add_argument("--warmup", type=int)
    parser.add_argument("--poses", help="fusion: ratem-world's poses.csv, to key by heading too")
    args = parser.parse_args()
    rows = read(args.trace)
    warmup = args.warmup if args.warmup is not None else 100 if args.what == "context" else 300
    if args.what == "fusion":
        fusion_bounds(rows, warmup, headings(args.poses) if args.poses else None)
    else:
        {"context": context_bounds, "aliasing": aliasing_bounds, "misses": misses,
         "symmetry": symmetry_bounds, "confidence": confidence_bounds}[args.what](rows, warmup)


if __name__ == "__main__":
    main()
