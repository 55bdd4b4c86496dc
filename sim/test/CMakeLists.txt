# sim unit tests
