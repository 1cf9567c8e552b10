// The depth-corrected scheme's rules, shared by the reference (reference.cpp, in double precision)
// and the fast path (depth_kernel.h, in float): docs/geometry.md "Depth-corrected rendering" is
// the long form.
//
// A ray meets the slab at camera coordinates (u*, v*) and raster coordinates (x*, y*). A point on
// it of disparity d (render/depth_map.h) projects into camera (j, k) at
//   x = x* + (j - u*) d,   y = y* + (k - v*) d r,   r = -(ds / du)(dv / dt)  (row_disparity_ratio)
// (the focal shear of the plane through it, geometry.h). The disparity maps are read at the
// nearest pixel, clamped to the image.
//
// 1. The cameras are those of the (u,v) cell around (u*, v*), with bilinear weights, as
//    uv-bilinear's, except that an axis weight under kMinAxisWeight counts as 0: a ray on a camera
//    row or column, or within rounding of it (float and double rarely agree on an exact 0 there),
//    gives the neighbouring row or column weight 0. (The plane schemes' fixed-point weights drop
//    such taps too, kernel.h.) Step 4 scales the weights to sum to one.
// 2. Each of them of non-zero weight proposes the depth of the surface the ray meets, as the
//    camera sees it: its map at (x*, y*), then its map where that disparity projects the ray's
//    point. The proposal holds when the last step moved the projection by at most
//    kDepthConsistencyPixels (the camera sees a surface there, on the ray); a camera on the ray
//    always holds. A camera of weight 0 proposes nothing and is not blended, so nothing of it is
//    read: neither its image nor its map, and a footprint need not name their tiles.
// 3. The ray's surface is the nearest (smallest disparity) proposal that holds; with none, the
//    proposal of the camera of largest weight (the first of the cell's order on a tie; its weight
//    is at least 1/4).
// 4. A camera sees that point unless its map where the point projects is nearer by more than
//    kOcclusionTolerance: then something else hides the point from it, and it is left out; the
//    others' weights are scaled to sum to one. When every camera of non-zero weight is left out,
//    the camera of largest weight is used alone.
// 5. Each camera's colour is bilinear in (s,t) at the point's projection (clamped to the image).
//
// Discontinuities: where the ray passes close to an edge in depth, a proposal or a visibility test
// can turn on a map value a rounding away (the nearest pixel of a lookup, a tolerance just met), so
// the float path and the double reference may choose different surfaces there. Away from them
// they agree within one level per channel (tests/render/depth_corrected_test.cpp).
#pragma once

namespace lf::detail {

inline constexpr int kDepthRefinements = 1;
inline constexpr double kMinAxisWeight = 1.0 / 2048;  // a power of two: exact in float
inline constexpr double kDepthConsistencyPixels = 0.5;
inline constexpr double kOcclusionTolerance = 0.25;  // disparity: pixels per camera step

}  // namespace lf::detail
