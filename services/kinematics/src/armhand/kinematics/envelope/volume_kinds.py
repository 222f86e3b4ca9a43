"""The kind numbers a volume is packed with for the compiled check (plain constants: the
volumes need them without loading the kernels)."""

KIND_HALF_SPACE = 0
KIND_BOX = 1
KIND_CYLINDER = 2
KIND_WORKSPACE = 3
