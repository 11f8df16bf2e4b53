# Cross build for arm64 (aarch64) with Debian's crossbuild-essential-arm64,
# against a sysroot holding Debian's :arm64 development packages
# (tools/cross-arm64.sh makes it). Pass -DR2D_SYSROOT=DIR.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

if(NOT R2D_SYSROOT)
  message(FATAL_ERROR "aarch64 toolchain: pass -DR2D_SYSROOT=DIR (tools/cross-arm64.sh makes one)")
endif()
# Seen again by try_compile projects, which do not get the cache.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES R2D_SYSROOT)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_SYSROOT ${R2D_SYSROOT})

# Libraries, headers and CMake packages from the sysroot only; programs run
# during the build (lcm-gen) from the host.
set(CMAKE_FIND_ROOT_PATH ${R2D_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

set(ENV{PKG_CONFIG_SYSROOT_DIR} ${R2D_SYSROOT})
set(ENV{PKG_CONFIG_LIBDIR}
    "${R2D_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${R2D_SYSROOT}/usr/share/pkgconfig")

# ctest (and gtest's test discovery) run the arm64 programs under qemu-user.
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64 -L ${R2D_SYSROOT})
