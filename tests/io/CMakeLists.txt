# tests of io/ (grainfork_add_test)
grainfork_add_test(NAME test_io SOURCES LammpsDataTest.cpp LIBS grainfork_io LABELS io)
