# expect-line: 7
# expect: unknown top-level key 'conections' (did you mean 'connections'?)
nodes:
  - name: source
    type: fixture.counter
  - {name: rec, type: fixture.recorder}
conections:
  - {from: source.cloud, to: rec.a}
