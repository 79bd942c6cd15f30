# Tests of vision/ (issue 11): pure libraries on synthetic frames rendered by
# ardop_vision_synthetic, the process on an isolated bus.
ardop_gtest(test_vision_camera LABEL vision SOURCES test_camera.cpp LIBS ardop_vision_synthetic)
ardop_gtest(test_vision_fast_mapper LABEL vision SOURCES test_fast_mapper.cpp LIBS ardop_vision_synthetic)
ardop_gtest(test_vision_detectors LABEL vision SOURCES test_detectors.cpp LIBS ardop_vision_synthetic)
ardop_gtest(test_vision_service LABEL vision SOURCES test_vision_service.cpp LIBS ardop_vision_service ardop_vision_synthetic)
