// Colours of parts and sides, shared by every gala picture.
#pragma once

#include "core/side.h"
#include "render/image.h"

namespace gala::render {

/// Colour of part id `part` in a one-side picture (gala-embodiment): a 20-colour palette
/// (Tableau 20 order), repeating.
Rgb part_colour(int part);

/// Colour of a point of `side` with part id `part` in pictures of episodes, where both
/// hands appear: right parts 0–5 red, yellow, green, magenta, orange, pink; left parts
/// 0–5 blue, cyan, violet, teal, light blue, lime; parts from 6 on repeat the list
/// (part mod 6). The same table as the rendered camera frames of gala-make-example
/// (docs/tools/gala-make-example.md), so clouds and camera frames match.
Rgb side_part_colour(Side side, int part);

}  // namespace gala::render
