# SfM by driving the COLMAP executable (Debian package colmap); database.db is read with SQLite.
find_library(SQLITE3_LIBRARY sqlite3 REQUIRED)
find_path(SQLITE3_INCLUDE_DIR sqlite3.h REQUIRED)
atlasgs_add_library(NAME sfm
  SRCS process.cc colmap_database.cc colmap_stages.cc colmap_triangulation.cc colmap_reconstruction.cc
  DEPS atlasgs_scene atlasgs_util ${SQLITE3_LIBRARY})
target_include_directories(atlasgs_sfm PRIVATE ${SQLITE3_INCLUDE_DIR})
atlasgs_add_test(NAME sfm SRCS process_test.cc colmap_triangulation_test.cc colmap_reconstruction_test.cc)
