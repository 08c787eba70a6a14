# expect-line: 7
# expect: node 'source' (tpsc.source.synthetic): parameter 'max_range': max_range must be > min_range
nodes:
  - name: source
    type: tpsc.source.synthetic
    params:
      max_range: 0.4
      min_range: 0.5
