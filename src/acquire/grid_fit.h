// A regular grid fitted to recorded camera positions. Real gantries and camera arrays do not place
// cameras exactly: the fit finds the affine grid position(j, k) = origin + j step_j + k step_k
// nearest (least squares) to the recorded positions and says how far they are from it.
#pragma once

#include <cstddef>
#include <span>

namespace lf {

struct PlanePoint {
  double x = 0, y = 0;
};

struct GridSample {
  int j = 0, k = 0;     // grid indices
  PlanePoint position;  // as recorded
};

struct GridFit {
  PlanePoint origin;                    // the fitted position of camera (0, 0)
  PlanePoint step_j, step_k;            // fitted displacement per step of j and of k
  double spacing_j = 0, spacing_k = 0;  // their lengths
  double angle_degrees = 0;             // between the two steps: 90 for a rectangular grid
  double rms_residual = 0;              // recorded minus fitted positions, in the positions' units
  double max_residual = 0;
  std::size_t worst = 0;  // the sample with the largest residual

  PlanePoint fitted(double j, double k) const;
  // The continuous grid indices (j, k) of a position: the fit inverted.
  PlanePoint grid_coordinates(PlanePoint position) const;
  // Residuals in units of the mean spacing.
  double mean_spacing() const { return 0.5 * (spacing_j + spacing_k); }
};

// Throws lf::Error if the samples do not determine a grid (fewer than three, all in one row or
// column of the grid, or positions that collapse the grid to a line).
GridFit fit_regular_grid(std::span<const GridSample> samples);

}  // namespace lf
