// Translation unit that owns the shared torch precompiled header (see atlasgs_helpers.cmake).
