# tests of io/ (grainfork_add_test)
