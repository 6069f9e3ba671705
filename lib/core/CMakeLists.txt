gala_module(core
  PUBLIC_PACKAGES fmt "nlohmann_json 3"
  PRIVATE_PACKAGES TBB yaml-cpp "PKG_CONFIG XXHASH libxxhash"
  HEADER_ONLY_PACKAGES valijson)

file(GLOB GALA_SCHEMA_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schemas/*.json)
list(SORT GALA_SCHEMA_FILES)
list(LENGTH GALA_SCHEMA_FILES GALA_SCHEMA_COUNT)
gala_embed_files(${CMAKE_CURRENT_BINARY_DIR}/embedded_schemas.cpp gala::schemas FILES ${GALA_SCHEMA_FILES})

gala_add_module(core
  SOURCES status.cpp side.cpp log.cpp progress.cpp hash.cpp rng.cpp parallel.cpp file.cpp json_schema.cpp yaml.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/embedded_schemas.cpp
  PUBLIC_DEPS fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE_DEPS TBB::tbb PkgConfig::XXHASH yaml-cpp $<BUILD_INTERFACE:valijson>)
target_compile_definitions(gala_core PRIVATE GALA_EMBEDDED_SCHEMA_COUNT=${GALA_SCHEMA_COUNT})
