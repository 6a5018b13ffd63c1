# tests of engine/ (grainfork_add_test)
