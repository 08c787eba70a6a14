# expect-line: 11
# expect: cycle without a delayed edge: a -> b -> a; add `delay: 1`
nodes:
  - {name: source, type: fixture.counter}
  - {name: a, type: fixture.fail, params: {fail_frame: 0, fail_in: none}}
  - {name: b, type: fixture.fail, params: {fail_frame: 0, fail_in: none}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec.a}
  - {from: b.cloud, to: rec.b}
  - {from: a.cloud, to: b.cloud}
  - {from: b.cloud, to: a.cloud}
