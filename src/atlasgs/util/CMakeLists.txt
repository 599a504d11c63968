atlasgs_add_library(NAME util TORCH
  SRCS npy.cc image_io.cc log.cc colormap.cc allocator.cc file_io.cc interrupt.cc process_memory.cc threads.cc
  DEPS ${ZIP_LIBRARY} ${STB_LIBRARY} nlohmann_json::nlohmann_json)
atlasgs_add_test(NAME util SRCS npy_test.cc image_io_test.cc file_io_test.cc threads_test.cc strings_test.cc)
