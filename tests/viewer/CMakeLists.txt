# Tests of ardop-view (issue 13): the protocol and state libraries directly,
# then the process on an isolated bus, driven by a WebSocket client and by
# headless Chromium (tests/viewer/*.sh).
ardop_gtest(test_viewer_websocket LABEL viewer SOURCES test_websocket.cpp LIBS ardop_viewer_core)
ardop_gtest(test_viewer_state LABEL viewer SOURCES test_viewer_state.cpp LIBS ardop_viewer_core)
