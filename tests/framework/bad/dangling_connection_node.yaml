# expect-line: 8
# expect: no node named 'sorce' (did you mean 'source'?)
nodes:
  - {name: source, type: fixture.counter}
  - name: rec
    type: fixture.recorder
connections:
  - {from: sorce.cloud, to: rec.a}
