# expect-line: 10
# expect: node 'filter' (tpsc.filter.particle): parameter 'min_particles': min_particles (600) must be <= max_particles (500)
# A combination no single range rules out: the filter's check, at validate time.
nodes:
  - name: filter
    type: tpsc.filter.particle
    params:
      adapt_particles: true
      max_particles: 500
      min_particles: 600
