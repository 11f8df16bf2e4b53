// Profile and planform curvature of an angle field over the 3x3
// neighbourhood (Zevenbergen & Thorne 1987, as in R2D-TTE Eqs. 1-3), per
// heading layer. Row i runs along y, column j along x; the coefficients
// are in the paper's per-cell form (no division by the cell size), and the
// flat case G^2 + H^2 = 0 is defined as zero curvature.
#pragma once

#include <cstdint>

namespace r2d {

struct CurvatureParts {
  double profile, planform, combined;  // combined = profile - planform
};

// From the nine values z[r][c] of a neighbourhood (z[1][1] the centre,
// z[0][*] the row i-1, z[*][0] the column j-1).
CurvatureParts curvature_3x3(const double z[3][3]);

// A whole rows x cols layer, row-major. A cell is valid only if it and its
// eight neighbours are; border cells are invalid. out and out_valid may not
// alias the inputs.
void curvature_layer(const float* field, const uint8_t* valid, int rows, int cols, float* out,
                     uint8_t* out_valid);

}  // namespace r2d
