# expect-line: 4
# expect: node name 'my.source' must start with a letter
nodes:
  - name: my.source
    type: fixture.counter
