# expect: --set 'filter.search_t=0.5'
# expect: parameter 'search_t': search_t (0.5) must be <= search_t_max (0.2)
# args: --set filter.search_t=0.5
nodes:
  - name: filter
    type: tpsc.filter.particle
