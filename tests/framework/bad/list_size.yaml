# expect-line: 6
# expect: parameter 'min' expects 3 numbers, got 2
nodes:
  - name: source
    type: tpsc.preprocessor.passthrough
    params: {min: [0, 0]}
