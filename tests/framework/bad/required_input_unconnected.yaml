# expect-line: 5
# expect: node 'rec' (fixture.recorder): required input 'a' (PointCloud) is not connected; e.g. {from: source.cloud, to: rec.a}
nodes:
  - {name: source, type: fixture.counter}
  - {name: rec, type: fixture.recorder}
