# expect-line: 7
# expect: node 'pcl' (tpsc.filter.pcl_tracker): parameter 'particles': particles (900) exceeds max_particles
nodes:
  - name: pcl
    type: tpsc.filter.pcl_tracker
    params:
      particles: 900
      max_particles: 800
