# expect-line: 8
# expect: parameter 'min_particles': min_particles (900) must be <= max_particles (500)
# Only one side written: the error lands on it, the other is the default.
nodes:
  - name: filter
    type: tpsc.filter.particle
    params:
      min_particles: 900
