# tests of branches/ (grainfork_add_test)
