# A small slice of the robustness corpus for CI: 4 short real sequences (both splits, an
# unorganized scene, every event kind), binary frames; builds in a few seconds.
name: ci
data_dir: ../data/real
frames: 40
format: binary
path_seed: 1
entries:
  - {name: test0_l20_hand_jump, scene: test0, label: 20, split: tune, speed: hand, variant: jump,
     mm: 10, deg: 2, rate: 30, jumps: ["20:5:15"]}
  - {name: test24_l20_fast_liftoff, scene: test24, label: 20, split: tune, speed: fast,
     variant: liftoff, mm: 20, deg: 4, rate: 20, lift_off: 0.06}
  - {name: test16_l20_hand_occlusion, scene: test16, label: 20, split: holdout, speed: hand,
     variant: occlusion, mm: 10, deg: 2, rate: 30, occluder: "12:28"}
  - {name: test43_l50_slow_drops, scene: test43, label: 50, split: holdout, speed: slow,
     variant: drops, mm: 2, deg: 0.5, rate: 30, hold: 5, drop: "9,10,25"}
synthetic:
  - {objects: [box], speeds: [1.75], split: tune}
