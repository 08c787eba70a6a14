# The robustness corpus (docs/robustness.md, "The corpus"): every usable labelled object of the
# five shared mOSD scenes x 3 speeds x 4 variants, built by `tpsc corpus build`, plus the
# built-in synthetic scene. Defaults are chosen on split `tune` and reported on split `holdout`.
name: robustness
data_dir: ../data/real   # relative to this file: tests/data/real
frames: 60                            # recorded frames per real sequence
format: binary                        # the reader's fast path (4.9 MB a frame); the whole corpus
                                      # at once: `corpus build --format binary_compressed` (1.5 MB)
path_seed: 1

scenes:
  - scene: test0            # two boxes on a table
    split: tune
    labels: [20, 30]
  - scene: test24           # a can lying in front of a box
    split: tune
    labels: [20, 30]
    skip:
      31: "the top of box 30 seen above the lying can: floats above the table (3380 points)"
  - scene: test31           # cans and tubes
    split: tune
    labels: [20, 30]
    skip:
      40: "a tube standing on the ring 20, not on the table: its bottom face would be wrong"
  - scene: test16           # stacked boxes
    split: holdout
    labels: [20]
    skip:
      30: "a stick standing on box 20, not on the table"
      40: "a box on top of the stick 30, 20 cm above the table"
  - scene: test43           # mixed objects, unorganized: rendered with default Kinect intrinsics
    split: holdout
    labels: [20, 30, 40, 50]
    skip:
      60: "a cup standing on box 50 (2278 points)"
      70: "cups stacked on cup 60"
      80: "the outside of the bowl (1549 points); the bowl is split into labels 80 and 81"
      81: "the inside of the same bowl (3502 points)"

# mm / deg: mean translation / yaw per moving frame; rate: frame rate [Hz].
speeds:
  slow: {mm: 2, deg: 0.5, rate: 30}
  hand: {mm: 10, deg: 2, rate: 30}
  fast: {mm: 20, deg: 4, rate: 20}

# Options of `tpsc make-sequence` in path mode (frames, rate, mm, deg, hold, lift_off, jumps,
# drop, occluder, path_seed, format); frame numbers are recorded frames (0..frames-1).
variants:
  plain: {hold: 6}                  # stops with 6 held frames at every second one
  liftoff: {lift_off: 0.06}         # the run around frame 30 is lifted 6 cm and put down
  jump: {jumps: ["30:5:15"]}        # at frame 30 the pose jumps 5 cm sideways and 15 deg
  occlusion: {occluder: "20:40"}    # a board sweeps in front of the object, covering it at 30

# One by one: frame drops (stamps jump) with holds, at hand speed, one per split.
entries:
  - {name: test0_l20_hand_drops, scene: test0, label: 20, split: tune, speed: hand,
     variant: drops, mm: 10, deg: 2, rate: 30, hold: 6, drop: "12,13,14,33,47"}
  - {name: test16_l20_hand_drops, scene: test16, label: 20, split: holdout, speed: hand,
     variant: drops, mm: 10, deg: 2, rate: 30, hold: 6, drop: "12,13,14,33,47"}

# Kidnap (docs/detection.md): a 15 cm / 30 deg jump between two frames at hand speed, and a
# 1 s gap (frames 20-49 not written) after which the object is 12 cm / 20 deg away; the restart
# from the global detector must find it within 10 frames.
  - {name: test0_l20_hand_kidnap, scene: test0, label: 20, split: tune, speed: hand,
     variant: kidnap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["30:15:30"]}
  - {name: test0_l20_hand_gap, scene: test0, label: 20, split: tune, speed: hand,
     variant: gap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["50:12:20"],
     drop: "20,21,22,23,24,25,26,27,28,29,30,31,32,33,34,35,36,37,38,39,40,41,42,43,44,45,46,47,48,49"}
  - {name: test24_l20_hand_kidnap, scene: test24, label: 20, split: tune, speed: hand,
     variant: kidnap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["30:15:30"]}
  - {name: test24_l20_hand_gap, scene: test24, label: 20, split: tune, speed: hand,
     variant: gap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["50:12:20"],
     drop: "20,21,22,23,24,25,26,27,28,29,30,31,32,33,34,35,36,37,38,39,40,41,42,43,44,45,46,47,48,49"}
  - {name: test31_l20_hand_kidnap, scene: test31, label: 20, split: tune, speed: hand,
     variant: kidnap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["30:15:30"]}
  - {name: test31_l20_hand_gap, scene: test31, label: 20, split: tune, speed: hand,
     variant: gap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["50:12:20"],
     drop: "20,21,22,23,24,25,26,27,28,29,30,31,32,33,34,35,36,37,38,39,40,41,42,43,44,45,46,47,48,49"}
  - {name: test16_l20_hand_kidnap, scene: test16, label: 20, split: holdout, speed: hand,
     variant: kidnap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["30:15:30"]}
  - {name: test16_l20_hand_gap, scene: test16, label: 20, split: holdout, speed: hand,
     variant: gap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["50:12:20"],
     drop: "20,21,22,23,24,25,26,27,28,29,30,31,32,33,34,35,36,37,38,39,40,41,42,43,44,45,46,47,48,49"}
  - {name: test43_l20_hand_kidnap, scene: test43, label: 20, split: holdout, speed: hand,
     variant: kidnap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["30:15:30"]}
  - {name: test43_l20_hand_gap, scene: test43, label: 20, split: holdout, speed: hand,
     variant: gap, mm: 10, deg: 2, rate: 30, hold: 6, jumps: ["50:12:20"],
     drop: "20,21,22,23,24,25,26,27,28,29,30,31,32,33,34,35,36,37,38,39,40,41,42,43,44,45,46,47,48,49"}

# The built-in scene (tpsc.source.synthetic): nothing to build; `source.speed` per entry. Its path moves
# about 5.7 mm a frame at speed 1 (30 Hz): 0.35, 1.75 and 3.5 are the real entries' 2, 10, 20 mm.
synthetic:
  - {objects: [box, juice, milk, kinectbox], speeds: [0.35, 1.75, 3.5], split: tune}

