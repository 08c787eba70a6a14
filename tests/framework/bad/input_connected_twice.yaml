# expect-line: 9
# expect: input 'rec.a' is already connected (from 'source.cloud' at line 8)
nodes:
  - {name: source, type: fixture.counter}
  - {name: other, type: fixture.counter}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: source.cloud, to: rec.a}
  - {from: other.cloud, to: rec.a}
