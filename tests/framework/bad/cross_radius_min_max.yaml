# expect-line: 7
# expect: node 'detector' (tpsc.primitive_detector.ransac): parameter 'radius_min': radius_min must be below radius_max
nodes:
  - name: detector
    type: tpsc.primitive_detector.ransac
    params:
      radius_min: 0.2
