# Exchange with the field's dataset layouts: DSRL/D4RL HDF5 and OmniSafe npz.
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET GLOBAL libzip)  # GLOBAL: tests write odd archives with it
pkg_check_modules(LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)
pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)
add_library(poce_interop STATIC hdf5_arrays.cc npz_arrays.cc exchange.cc)
target_link_libraries(poce_interop PUBLIC poce_shared poce_task_specs PRIVATE PkgConfig::HDF5 PkgConfig::LIBZIP PkgConfig::LIBCRYPTO PkgConfig::ZLIB)
