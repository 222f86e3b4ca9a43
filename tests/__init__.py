"""The test suite as a package: every folder is a subpackage, so a helper is imported by its
full name (`from tests.fixtures.arm_cell import arm_cell`) from any folder, and test files in
different folders may share a basename."""
