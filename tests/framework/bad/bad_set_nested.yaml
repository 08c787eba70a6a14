# args: --set filter.likelihood.alpah_c=0.5
# expect: --set 'filter.likelihood.alpah_c=0.5': component 'filter.likelihood' (fixture.likelihood): unknown parameter 'alpah_c' (did you mean 'alpha_c'?)
nodes:
  - {name: source, type: fixture.counter}
  - {name: filter, type: fixture.filter}
connections:
  - {from: source.cloud, to: filter.cloud}
