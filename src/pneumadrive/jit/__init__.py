"""How kernels are compiled: the dispatcher (:mod:`~pneumadrive.jit.dispatcher`), the
cache folder (:mod:`~pneumadrive.jit.cache`), modules generated per set of plug-ins
(:mod:`~pneumadrive.jit.codegen`), and the one door to numba's internals
(:mod:`~pneumadrive.jit.door`)."""
