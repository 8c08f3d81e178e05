// The precompiled header of osteon::registration: Eigen and nanoflann, parsed once per build.
#pragma once
#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <Eigen/Sparse>
#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>
