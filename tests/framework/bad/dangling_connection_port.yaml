# expect-line: 8
# expect: node 'rec' (fixture.recorder) has no input 'c'; inputs: a, b
nodes:
  - {name: source, type: fixture.counter}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec.a}
  - {from: source.cloud, to: rec.c}
