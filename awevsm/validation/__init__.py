"""``awevsm validate``: the validation cases, their report, the MegAWES reference table and the
AVL (optvl) harness used by the tests and benchmarks."""
