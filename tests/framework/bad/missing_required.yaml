# expect-line: 6
# expect: node 'boom' (fixture.fail): missing required parameter 'fail_frame'
nodes:
  - name: source
    type: fixture.counter
  - name: boom
    type: fixture.fail
connections:
  - {from: source.cloud, to: boom.cloud}
