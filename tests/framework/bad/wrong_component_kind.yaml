# expect-line: 7
# expect: component 'filter.likelihood' (tpsc.preprocessor.passthrough): 'tpsc.preprocessor.passthrough' is a preprocessor component, expected a likelihood
nodes:
  - {name: source, type: fixture.counter}
  - name: filter
    type: fixture.filter
    params: {likelihood: tpsc.preprocessor.passthrough}
connections:
  - {from: source.cloud, to: filter.cloud}
