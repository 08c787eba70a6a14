add_subdirectory(tpsc)
