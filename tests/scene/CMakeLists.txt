# Tests of the one scene loader (services/scene): every default scene loads,
# derived heights follow the table, strictness about keys.
ardop_gtest(test_scene LABEL services SOURCES test_scene.cpp LIBS ardop_scene)
