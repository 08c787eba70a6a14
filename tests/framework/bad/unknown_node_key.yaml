# expect-line: 5
# expect: unknown node key 'parms' (did you mean 'params'?)
nodes:
  - name: source
    parms: {frames: 3}
    type: fixture.counter
