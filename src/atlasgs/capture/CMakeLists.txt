# Raw captures of public datasets (ScanNet .sens) converted to the AtlasGS layout.
find_package(ZLIB REQUIRED)
atlasgs_add_library(NAME capture
  SRCS import_common.cc scannet_sens.cc scannet_import.cc undistort.cc scannetpp_import.cc
  DEPS atlasgs_scene atlasgs_util ZLIB::ZLIB)
atlasgs_add_test(NAME capture SRCS scannet_import_test.cc scannetpp_import_test.cc)
