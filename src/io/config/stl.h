// STL triangle meshes for user-supplied walls (cup, ring, lid) and for `export-mesh`.
// Both flavours are read: binary (80-byte header, uint32 count, 50 bytes per facet) and
// ASCII (solid / facet normal / outer loop / vertex x3 / endloop / endfacet / endsolid).
// The facet normals in the file are ignored; the mesh recomputes them from the corners.
#pragma once

#include <cstddef>
#include <string>

#include "shear/cell_geometry.h"

namespace cofsweep::config {

// Binary if the size is exactly 84 + 50 * (triangle count in the header), even when the
// header starts with "solid"; otherwise ASCII if the text starts with "solid".
// Throws InputError (line 0 for binary, the line for ASCII) for a file that cannot be
// read, is empty, truncated, malformed, has a non-finite coordinate, a zero-area facet
// or no facets at all.
dem::TriangleSoup read_stl(const std::string& path);

// Writes the triangles as ASCII STL with round-trip exact coordinates and facet normals
// from the corner order (right hand). Throws InputError if the file cannot be written.
void write_stl_ascii(const std::string& path, const std::string& solid_name, const dem::TriangleSoup& triangles);

}  // namespace cofsweep::config
