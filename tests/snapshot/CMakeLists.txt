# tests of snapshot/ (grainfork_add_test)
