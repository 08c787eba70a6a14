# expect-line: 7
# expect: node 'source' (tpsc.synthetic): parameter 'max_range': max_range must be > min_range
nodes:
  - name: source
    type: tpsc.synthetic
    params:
      max_range: 0.4
      min_range: 0.5
