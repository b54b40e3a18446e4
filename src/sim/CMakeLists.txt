henav_add_library(sim
  SOURCES
    rng.cpp
    semantic.cpp
    primitive.cpp
    world.cpp
    world_gen.cpp
    depth_camera.cpp
    png.cpp
    svg.cpp
    trial.cpp
    campaign.cpp
    report.cpp
    trial_svg.cpp
    ssc_dataset.cpp
  PUBLIC_DEPS henav::core henav::plan henav::pipeline
  PRIVATE_DEPS fcl)
