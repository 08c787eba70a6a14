# expect: the pipeline is empty
