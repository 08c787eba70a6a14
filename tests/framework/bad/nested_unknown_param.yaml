# expect-line: 9
# expect: component 'filter.likelihood' (fixture.likelihood): unknown parameter 'alpha' (did you mean 'alpha_c'?)
nodes:
  - {name: source, type: fixture.counter}
  - name: filter
    type: fixture.filter
    params:
      likelihood:
        {type: fixture.likelihood, params: {alpha: 0.5}}
connections:
  - {from: source.cloud, to: filter.cloud}
