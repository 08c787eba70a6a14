# expect-line: 7
# expect: connection 'to' must be node.port, got 'rec'
nodes:
  - {name: source, type: fixture.counter}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec}
