# args: --set source.frames=many
# expect: --set 'source.frames=many': node 'source' (fixture.counter): parameter 'frames' expects int, got 'many'
nodes:
  - {name: source, type: fixture.counter}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec.a}
