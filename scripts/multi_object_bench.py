#!/usr/bin/env python3
"""Several objects at once (docs/multi-object.md): frames/s, CPU time and shared preprocessing per
number of objects, and each object's accuracy against its single-object run on the same path.

  scripts/multi_object_bench.py --tpsc build/apps/tpsc/tpsc [--objects 1,2,3,5] [--repeats 3]
                                [--parallel N] [--speed-only]

For N objects it writes the pipeline of pipelines/multi_object.yaml's pattern (shared fuse,
crop_objects, voxel grid, normals, visible_models; per object crop, detector, solver, CPU filter,
evaluation) for
the first N objects of a fixed 5-object layout (two rows on the table), runs it `--repeats` times
and, per object, pipelines/tpsc.yaml with the scene holding only that object on the same path.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile

OBJECTS = ["box", "soda_can", "juice", "milk", "ball"]
OFFSETS = [(-0.35, -0.15), (0.0, -0.15), (0.35, -0.15), (-0.175, 0.17), (0.175, 0.17)]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def pipeline(objs, offsets, occlusion=False):
    """The multi-object pipeline text for these objects (object k: ports model<k>/groundtruth<k>);
    with `occlusion`, each filter's model comes through tpsc.preprocessor.visible_models."""
    suf = lambda k: "" if k == 0 else str(k)
    off = ", ".join("%g, %g" % xy for xy in offsets)
    y = ["name: multi_object_%d" % len(objs), "seed: 1", "frames: 150", "nodes:",
         "  - {name: source, type: tpsc.source.synthetic, params: {objects: \"%s\", offsets: [%s]}}"
         % (", ".join(objs), off),
         "  - {name: fuse, type: tpsc.preprocessor.fuse}",
         "  - {name: crop, type: tpsc.preprocessor.crop_objects, params: {margin: 0.14, start_margin: 0.02}}",
         "  - {name: voxel, type: tpsc.preprocessor.voxel_grid, params: {leaf: 0.005}}",
         "  - {name: normals, type: tpsc.preprocessor.normals, params: {radius: 0.015}}"]
    if occlusion:
        y.append("  - {name: visible, type: tpsc.preprocessor.visible_models}")
    for o in objs:
        y += ["  - {name: crop_%s, type: tpsc.preprocessor.crop, params: {margin: 0.14, start_margin: 0.02}}" % o,
              "  - {name: detector_%s, type: tpsc.primitive_detector.ransac, params: {margin: 0.09, "
              "distance_threshold: 0.004, min_inliers: 60, max_primitives: 5}}" % o,
              "  - {name: solver_%s, type: tpsc.constraint_solver.psc, params: {max_angle_deg: 15, max_distance: 0.015}}" % o,
              "  - {name: filter_%s, type: tpsc.filter.particle, params: {adapt_particles: true, min_particles: 150, "
              "max_particles: 500, init: groundtruth, velocity: 0.8, likelihood: {type: tpsc.likelihood.fused, "
              "params: {radius: 0.01, sigma: 0.01, alpha_c: 0.1}}}}" % o,
              "  - {name: evaluation_%s, type: tpsc.sink.evaluation, params: {folder: evaluation/%s}}" % (o, o)]
    c = ["source.frame -> fuse.frame", "fuse.cloud -> crop.cloud", "crop.cloud -> voxel.cloud",
         "voxel.cloud -> normals.cloud"]
    for k, o in enumerate(objs):
        s = suf(k)
        c += ["source.model%s -> crop.model%s" % (s, s), "source.groundtruth%s -> crop.groundtruth%s" % (s, s),
              "filter_%s.estimate -> crop.estimate%s ~" % (o, s),
              "normals.cloud -> crop_%s.cloud" % o, "filter_%s.estimate -> crop_%s.estimate ~" % (o, o),
              "source.groundtruth%s -> crop_%s.groundtruth" % (s, o), "source.model%s -> crop_%s.model" % (s, o),
              "crop_%s.cloud -> detector_%s.cloud" % (o, o), "filter_%s.estimate -> detector_%s.estimate ~" % (o, o),
              "source.model%s -> detector_%s.model" % (s, o), "detector_%s.primitives -> solver_%s.primitives" % (o, o),
              "source.model%s -> solver_%s.model" % (s, o), "filter_%s.estimate -> solver_%s.estimate ~" % (o, o),
              "crop_%s.cloud -> filter_%s.cloud" % (o, o), "solver_%s.constraints -> filter_%s.constraints" % (o, o),
              ("visible.model%s -> filter_%s.model" if occlusion else "source.model%s -> filter_%s.model") % (s, o),
              "source.groundtruth%s -> filter_%s.groundtruth" % (s, o),
              "filter_%s.estimate -> evaluation_%s.estimate" % (o, o),
              "source.groundtruth%s -> evaluation_%s.groundtruth" % (s, o), "source.model%s -> evaluation_%s.model" % (s, o)]
        if occlusion:
            c += ["source.model%s -> visible.model%s" % (s, s), "filter_%s.estimate -> visible.estimate%s ~" % (o, s)]
    if occlusion:
        c.append("normals.cloud -> visible.cloud")
    y.append("connections:")
    for e in c:
        a, b = e.rstrip(" ~").split(" -> ")
        y.append("  - {from: %s, to: %s%s}" % (a, b, ", delay: 1" if e.endswith("~") else ""))
    return "\n".join(y) + "\n"


def run(tpsc, args, out):
    """One `tpsc run`: its metrics and the CPU seconds (user + system) it took."""
    before = os.times()
    subprocess.run([tpsc, "run"] + args + ["--out", out, "--quiet"], check=True,
                   stdout=subprocess.DEVNULL)
    after = os.times()
    cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    with open(os.path.join(out, "metrics.json")) as f:
        return json.load(f), cpu


def rms(e, keys, group):
    return math.sqrt(sum(e[group][k] ** 2 for k in keys))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tpsc", default=os.path.join(ROOT, "build/apps/tpsc/tpsc"))
    ap.add_argument("--objects", default="1,2,3,5")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-occlusion", action="store_true",
                    help="feed each filter the whole model (no tpsc.preprocessor.visible_models)")
    ap.add_argument("--parallel", type=int, default=None,
                    help="run the multi-object pipelines with `parallel: N` (default: theirs)")
    ap.add_argument("--speed-only", action="store_true",
                    help="no single-object runs, no accuracy lines: frames/s and CPU time only")
    a = ap.parse_args()
    extra = [] if a.parallel is None else ["--set", "parallel=%d" % a.parallel]
    work = tempfile.mkdtemp(prefix="tpsc_multi_")
    print("load average %.2f %.2f %.2f" % os.getloadavg())
    single = {}
    for k, o in enumerate([] if a.speed_only else OBJECTS):
        m, _ = run(a.tpsc, [os.path.join(ROOT, "pipelines/tpsc.yaml"), "--set", "source.objects=" + o,
                            "--set", "source.offsets=[%g, %g]" % OFFSETS[k]], os.path.join(work, "single_" + o))
        single[o] = m["nodes"]["evaluation"]
    print("N  fps(median)  cpu_ms/frame(median)  shared_points  stage medians [ms]")
    for n in [int(x) for x in a.objects.split(",")]:
        objs = OBJECTS[:n]
        path = os.path.join(work, "multi_%d.yaml" % n)
        with open(path, "w") as f:
            f.write(pipeline(objs, OFFSETS[:n], occlusion=not a.no_occlusion))
        fps, cpu, runs = [], [], []
        for r in range(a.repeats):
            m, c = run(a.tpsc, [path] + extra, os.path.join(work, "multi_%d_%d" % (n, r)))
            fps.append(m["fps_after_first"])
            cpu.append(1000.0 * c / m["frames"])
            runs.append(m)
        st = runs[0]["stages"]
        med = lambda key: statistics.median(x["stages"][key]["median_ms"] for x in runs)
        per = statistics.median(sum(v["median_ms"] for k, v in x["stages"].items() if k.endswith(tuple("_" + o for o in objs)))
                                for x in runs)
        print("%d  %5.1f  %5.1f  %6d  shared: fuse %.2f crop %.2f voxel %.2f normals %.2f; per-object sum %.2f; source %.2f"
              % (n, statistics.median(fps), statistics.median(cpu), runs[0]["nodes"]["normals"]["points_out_mean"],
                 med("fuse"), med("crop"), med("voxel"), med("normals"), per, med("source")))
        for o in [] if a.speed_only else objs:
            e, s = runs[0]["nodes"]["evaluation_" + o], single[o]
            t_m, t_s = rms(e, "xyz", "rms_mm"), rms(s, "xyz", "rms_mm")
            r_m, r_s = rms(e, ["roll", "pitch", "yaw"], "rms_deg"), rms(s, ["roll", "pitch", "yaw"], "rms_deg")
            print("   %-9s RMS %.3f mm %.3f deg; alone %.3f mm %.3f deg; ratio %.2f %s" %
                  (o, t_m, r_m, t_s, r_s, t_m / t_s, "%.2f" % (r_m / r_s) if r_s > 0 else "-"))
    print("load average %.2f %.2f %.2f" % os.getloadavg())
    return 0


if __name__ == "__main__":
    sys.exit(main())
