#!/usr/bin/env python3
"""Turns the synthetic scene's recording (tests/live/record_synthetic.yaml) into a rig that
tpsc.source.sequence, `tpsc publish` and tpsc.dds.source.pointcloud all read: one list file per camera
('stamp file', the ground truth's stamps) and rig.yaml [{name, topic, pose, path}]."""
import os
import sys

import yaml

rec, topic_prefix = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "/tpsc")
cams = yaml.safe_load(open(os.path.join(rec, "cameras.yaml")))["cameras"]
stamps = [float(l.split()[0]) for l in open(os.path.join(rec, "groundtruth.txt"))
          if l.strip() and not l.startswith("#")]
rig = []
for k, c in enumerate(cams):
    files = sorted(f for f in os.listdir(rec) if f.endswith("_cam%d.pcd" % k))
    n = min(len(files), len(stamps))
    with open(os.path.join(rec, "%s.txt" % c["name"]), "w") as out:
        for i in range(n):
            out.write("%.6f %s\n" % (stamps[i], files[i]))
    w = c["world_from_camera"]
    rig.append({"name": c["name"], "topic": "%s/%s/points" % (topic_prefix, c["name"]),
                "pose": list(w["t"]) + list(w["q"]), "path": "%s.txt" % c["name"]})
yaml.safe_dump({"cameras": rig}, open(os.path.join(rec, "rig.yaml"), "w"),
               default_flow_style=None)
print(os.path.join(rec, "rig.yaml"))
