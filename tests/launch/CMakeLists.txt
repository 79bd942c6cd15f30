# The launcher's pure parts: launch profiles and the restart policy.
ardop_gtest(test_launch_profile LABEL tools SOURCES test_profile.cpp LIBS ardop_launch)
ardop_gtest(test_launch_supervision LABEL tools SOURCES test_supervision.cpp LIBS ardop_launch)
