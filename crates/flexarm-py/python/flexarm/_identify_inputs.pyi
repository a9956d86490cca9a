# flexarm._identify_inputs: the inputs of flexarm.identify, read and checked
# (private: every name starts with an underscore, and flexarm.identification.pyi
# stubs the public ones). This stub keeps mypy.stubtest from type-checking the
# module's source as if it were its stub.
