"""The lap solver: the numba kernel (:mod:`.kernel`) and its public wrapper (:mod:`.lap`)."""
