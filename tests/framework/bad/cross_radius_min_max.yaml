# expect-line: 7
# expect: node 'detector' (tpsc.primitive_detector): parameter 'radius_min': radius_min must be below radius_max
nodes:
  - name: detector
    type: tpsc.primitive_detector
    params:
      radius_min: 0.2
