# ardop_image_codec: the compression of the camera messages (image_t) shared by
# every camera publisher (ardop-sim --compress, ardop-kinect --compress) and
# the decoding their consumers use. Pure: buffers in, buffers out (OpenCV's
# PNG and JPEG codecs).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(ardop_image_codec src/image_codec.cpp)
target_include_directories(ardop_image_codec PUBLIC include)
target_include_directories(ardop_image_codec SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ardop_image_codec PUBLIC ardop_lcmtypes PRIVATE ${OpenCV_LIBS})
