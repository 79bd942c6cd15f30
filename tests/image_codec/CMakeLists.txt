# Tests of services/image_codec (label vision): the camera messages' PNG / JPEG
# coding shared by ardop-sim --compress and ardop-kinect --compress.
ardop_gtest(test_image_codec LABEL vision SOURCES test_image_codec.cpp LIBS ardop_image_codec)
