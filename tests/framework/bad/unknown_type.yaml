# expect-line: 5
# expect: unknown component type 'tpsc.test_clod' (did you mean 'tpsc.source.test_cloud'?); run `tpsc plugins`
nodes:
  - name: source
    type: tpsc.test_clod
