// Object models (method.md §2): primitives in the object frame, per-face appearance, a surface
// sample, symmetry analysis and environment constraints, read from a YAML model file
// (docs/models.md). Used by the `tpsc.source.model` node, the synthetic scene and anyone who needs a
// model without a pipeline (link `tpsc_model_core`).
//
// Conventions beyond sdk/types.h:
// - A Plane with radius > 0 is a disc of that radius centred at `point` (half_u = half_v = radius
//   give its bounding square, so code that only knows rectangles stays conservative).
// - A Cylinder's `u` is the reference direction (perpendicular to the axis) from which the angle
//   of its texture coordinate is measured; a Sphere's `direction` is its pole and `u` its zero
//   meridian. Cylinder mantles are open: caps are separate (disc) planes.
// - The shorthand builders put the object origin at the centre of the shape's bounding box, with
//   z up (the cylinder's axis, the box's height).
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"

namespace tpsc::model {

// Every parse or validation error. what() is one line: "file:line:col: message" when the error
// has a place in a YAML file, else "file: message".
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Rgb {
  std::uint8_t r = 200, g = 200, b = 200;
};

enum class TextureKind : std::uint8_t {
  Solid,    // color everywhere
  Stripes,  // color / color2 alternating along texture coordinate `axis`, each period/2 wide
  Checker,  // color / color2 in squares of period/2 in both texture coordinates
  Band,     // color2 where the texture coordinate `axis` lies in [from, to], else color
};

const char* to_string(TextureKind k);

// How a primitive looks. Texture coordinates (metres on the surface, see texture_coords()):
//   plane: (a, b) = ((p - point)·u, (p - point)·v)
//   cylinder: (a, b) = (radius · angle from u about the axis in [-pi, pi), height along the axis)
//   sphere: (a, b) = (radius · longitude from u about the pole, radius · latitude)
struct Appearance {
  TextureKind texture = TextureKind::Solid;
  Rgb color;
  Rgb color2{40, 40, 40};
  double period = 0.02;         // Stripes, Checker [m]
  int axis = 0;                 // Stripes, Band: 0 = a (u), 1 = b (v)
  double from = 0.0, to = 0.0;  // Band [m]
};

// A model as loaded: what crosses the plugin boundary (`object`) plus what only renderers need.
struct Model {
  sdk::ObjectModel object;             // name, primitives, surface, environment, symmetry
  std::vector<Appearance> appearance;  // one per object.primitives entry, same order
  std::string source;                  // the file it was read from ("builtin:<name>" if embedded)
  std::string symmetry_rule = "auto";  // auto | shape | none | explicit (see analyse_symmetry)
};

// ---- Loading -----------------------------------------------------------------------------------

// Parses a model file. Relative `surface: {file: ...}` paths are resolved against the file's
// directory. Throws ModelError ("file:line:col: message") for unknown keys, bad values, duplicate
// or unknown primitive names, unreadable files.
Model load_model_file(const std::string& path);

// Same, from text; `source_name` is used in error messages, `base_dir` for relative surface files.
Model parse_model(const std::string& yaml_text, const std::string& source_name,
                  const std::string& base_dir = ".");

// Path of the built-in model `name`: the first of <dir>/<name>.yaml and <dir>/models/<name>.yaml
// over `data_path`, then the source tree's models/ (build tree) and the installed
// share/tpsc/models. Returns an empty string when none exists.
std::string find_model(const std::string& name, const std::vector<std::string>& data_path);

// Names of the built-in models (those embedded in the library at build time from models/*.yaml).
std::vector<std::string> builtin_model_names();

// `name_or_path`: a path (contains '/' or ends in .yaml/.yml) is loaded as a file; otherwise the
// built-in model is looked up with find_model() and, if no file is found, the copy embedded in the
// library is used. Throws ModelError naming what was searched when nothing matches.
Model load_model(const std::string& name_or_path, const std::vector<std::string>& data_path = {});

// ---- Building ----------------------------------------------------------------------------------

// Shorthand builders (object origin at the centre). Faces and their outward normals:
//   box: front +x, back -x, left +y, right -y, top +z, bottom -z; size = full edge lengths.
//   cylinder: mantle (axis +z, height [-h/2, h/2]), top (disc at +h/2), bottom (disc at -h/2).
//   sphere: one primitive named `name`.
std::vector<sdk::Primitive> box_faces(const sdk::Vec3& size);
std::vector<sdk::Primitive> cylinder_faces(double radius, double height);
sdk::Primitive sphere_primitive(double radius, const std::string& name = "sphere");

// Moves primitives by a pose (point, direction, u, v rotated/translated).
sdk::Primitive transform(const sdk::Primitive& p, const sdk::Pose& pose);

// Fills in the derived parts of a model from its primitives and appearance: the surface sample if
// the model has none yet (spacing <= 0: automatic, about `target_points` points; a loaded model
// cloud is kept — clear object.surface to resample), half_extent and — unless the rule is
// "explicit" — the symmetry axes.
void finalize(Model& model, double spacing = 0.0, int target_points = 1000);

// ---- Surface -----------------------------------------------------------------------------------

// Texture coordinates of a point p (on the primitive, in the primitive's frame).
std::array<double, 2> texture_coords(const sdk::Primitive& prim, const sdk::Vec3& p);
// Colour of the primitive at point p.
Rgb shade(const Appearance& look, const sdk::Primitive& prim, const sdk::Vec3& p);

double surface_area(const std::vector<sdk::Primitive>& prims);
// Spacing that gives about `target_points` samples over `prims`, clamped to [1 mm, 5 cm].
double auto_spacing(const std::vector<sdk::Primitive>& prims, int target_points);

// Deterministic sample: a regular grid on rectangles, rings on discs, a (angle x height) grid on
// cylinder mantles and a Fibonacci lattice on spheres, about one point per spacing². Outward unit
// normals, colours from shade(). Unbounded primitives are skipped. frame_id "object".
// `appearance` may be empty (then every point is Appearance{}.color).
sdk::PointCloud sample_surface(const std::vector<sdk::Primitive>& prims,
                               const std::vector<Appearance>& appearance, double spacing);

// Area-weighted sampling of a triangle mesh (PLY with faces, OBJ, STL; mesh_formats.h) at about one
// point per spacing^2, with face normals (turned outward when the mesh is wound inside out) and
// vertex colours interpolated where the mesh has them. Returns false with a one-line `error`
// naming the file when it is missing, not a readable mesh, has no area, or would give more than
// `max_points` points. (mesh_io.cpp)
bool sample_mesh(const std::string& path, double spacing, sdk::PointCloud& out, std::string& error,
                 double max_points = 2e7);
// .obj / .stl, or a .ply whose header declares faces.
bool is_mesh_file(const std::string& path);

// A model surface from a file: a cloud (.pcd, .ply without faces; load_surface_cloud) or a mesh
// (.ply with faces, .obj, .stl; sample_mesh at `mesh_spacing`), then thinned to at most
// `target_points` (<= 0: all). Throws ModelError naming the file.
sdk::PointCloud load_surface_file(const std::string& path, double mesh_spacing, int target_points);

// At most `target_points` points of `in` (all of it when it has fewer): on the finest grid whose
// occupied cells number at most target_points, the point nearest each cell's centre (real points,
// their normals and colours kept; input order). Deterministic.
sdk::PointCloud thin_surface(const sdk::PointCloud& in, int target_points);

// Loads a model cloud (.pcd or .ply, PCL io) with normals and colours if the file has them.
// Throws ModelError naming the file when it cannot be read or is empty. (surface_io.cpp)
sdk::PointCloud load_surface_cloud(const std::string& path);

// ---- Geometry ----------------------------------------------------------------------------------

// Half sizes of the origin-centred axis-aligned box that contains every bounded primitive.
sdk::Vec3 half_extent(const std::vector<sdk::Primitive>& prims);
// max over the (bounded) surface of dir · (R p), R row-major 3x3: the support function, e.g. with
// dir = (0, 0, -1) minus the height of the lowest point of the rotated object above its origin.
double support(const std::vector<sdk::Primitive>& prims, const double R[9], const sdk::Vec3& dir);

// Symmetry analysis (method.md §2), directions in the object frame of the continuous rotational
// symmetries whose axis passes through the object origin:
//  - geometry: every primitive must map onto itself under rotation about the axis: spheres
//    centred on it, cylinders and discs coaxial with it, unbounded planes normal to it; any
//    rectangle breaks it. Concentric spheres only: all three axes (1,0,0), (0,1,0), (0,0,1).
//  - appearance (unless use_appearance is false): the colour must not vary with the angle about
//    the axis: Solid anywhere; on cylinder mantles Band/Stripes along the height (axis = 1);
//    discs Solid only; spheres Solid or Band/Stripes in latitude when the axis is the pole.
// So a can with a label band has 1 axis; a uniformly coloured ball 3; any box 0.
std::vector<sdk::Vec3> analyse_symmetry(const std::vector<sdk::Primitive>& prims,
                                        const std::vector<Appearance>& appearance,
                                        bool use_appearance = true);

// Index of the primitive named `name`, or -1.
int find_primitive(const sdk::ObjectModel& model, const std::string& name);

}  // namespace tpsc::model
