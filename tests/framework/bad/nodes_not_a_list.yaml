# expect-line: 4
# expect: 'nodes' must be a non-empty list
nodes:
  source: {type: fixture.counter}
