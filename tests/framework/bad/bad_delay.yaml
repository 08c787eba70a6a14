# expect-line: 7
# expect: connection 'delay' must be 0 or 1, got '2'
nodes:
  - {name: source, type: fixture.counter}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec.a, delay: 2}
