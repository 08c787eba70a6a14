# args: --set sink.frames=3
# expect: --set 'sink.frames=3': no node named 'sink'
nodes:
  - {name: source, type: fixture.counter}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec.a}
