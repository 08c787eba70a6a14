# expect-line: 10
# expect: node 'filter' (tpsc.particle_filter): parameter 'min_particles': min_particles (600) must be <= max_particles (500)
# A combination no single range rules out: the filter's check, at validate time.
nodes:
  - name: filter
    type: tpsc.particle_filter
    params:
      adapt_particles: true
      max_particles: 500
      min_particles: 600
