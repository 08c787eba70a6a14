# expect-line: 8
# expect: parameter 'lost_likelihood': lost_likelihood (0.01) must be <= degraded_likelihood (0.001)
nodes:
  - name: filter
    type: tpsc.filter.particle
    params:
      degraded_likelihood: 0.001
      lost_likelihood: 0.01
