grainfork_add_test(NAME test_run SOURCES ConfigTest.cpp ProtocolTest.cpp PipelineTest.cpp
                   EventDetectorsTest.cpp EventRunTest.cpp
                   LIBS grainfork_run LABELS run)
