# expect-line: 5
# expect: 'fixture.likelihood' is a likelihood component, not a pipeline node
nodes:
  - name: lik
    type: fixture.likelihood
