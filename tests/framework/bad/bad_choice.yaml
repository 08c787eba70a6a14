# expect-line: 7
# expect: parameter 'fail_in' must be one of none, process, configure, finish, invalid, got 'proces' (did you mean 'process'?)
nodes:
  - {name: source, type: fixture.counter}
  - name: boom
    type: fixture.fail
    params: {fail_frame: 1, fail_in: proces}
connections:
  - {from: source.cloud, to: boom.cloud}
