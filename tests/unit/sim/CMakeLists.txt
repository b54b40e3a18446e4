henav_add_test_executable(henav_sim_tests
  SOURCES test_rng.cpp test_primitive.cpp test_world.cpp test_world_gen.cpp test_voxel.cpp test_camera.cpp
          test_svg.cpp test_png.cpp test_trial.cpp test_campaign.cpp test_report.cpp
          test_ssc_dataset.cpp
  LIBS henav::sim)
