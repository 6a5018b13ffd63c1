# tests of analysis/ (grainfork_add_test)
