# ardop-spy, the terminal spy, and ardop_spy_codec, its pure core: the .lcm
# parser, LCM fingerprints, the dynamic codec, message text and the channel
# table. The catalogue's .lcm files are embedded at build time.
set(catalogue_cpp ${CMAKE_CURRENT_BINARY_DIR}/embedded_catalogue.cpp)
string(REPLACE ";" "|" lcm_file_list "${ARDOP_LCM_FILES}")
add_custom_command(
  OUTPUT ${catalogue_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${catalogue_cpp} -DFILES=${lcm_file_list}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_catalogue.cmake
  DEPENDS ${ARDOP_LCM_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_catalogue.cmake
  COMMENT "ardop-spy: embedding the message catalogue"
  VERBATIM)

add_library(ardop_spy_codec STATIC
  src/schema.cpp
  src/codec.cpp
  src/format.cpp
  src/channel_table.cpp
  ${catalogue_cpp})
target_include_directories(ardop_spy_codec PUBLIC include)

add_executable(ardop-spy src/main.cpp)
target_link_libraries(ardop-spy PRIVATE ardop_spy_codec ardop_runtime)
