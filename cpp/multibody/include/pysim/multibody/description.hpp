// Loader of the system description, in the spirit of SD/FAST's system description file.
//
//   # comment to the end of the line
//   body = basebody  inb = ground  joint = free      # the base: a free joint to ground, all prescribed
//     prescribed = 1
//     mass = 1500                     # [kg]
//     inertia = 4000 3000 5000        # [kg m^2] about the mass centre: 3 (diagonal) or 9 (row-major)
//     bodytojoint = 0 0 0             # [m] mass centre -> joint, reference configuration
//     inbtojoint = 0 0 0              # [m] inboard mass centre -> joint
//   body = gimbal  inb = basebody  joint = pin        # joint = pin | ujoint | free
//     pin = 0 0 1                     # pin axis; a u-joint has two pin lines (pin 1, then pin 2)
//     spring = 0.0                    # [N m/rad] per pin axis (optional)
//     damping = 0.0                   # [N m s/rad] per pin axis (optional)
//   bushing = umbilical  bodies = gimbal platform
//     location = 0 0 0                # [m] from the first body's mass centre, its axes
//     stiffness = kx ky kz krx kry krz   # 6 (diagonal) or 36 (row-major)
//     damping = cx cy cz crx cry crz     # 6 or 36 (optional)
//   pointforce = vc1  bodies = gimbal platform
//     location = 0 0 0                # [m] from the first body's mass centre, its axes
//     direction = 0 0 1               # line of action in the first body's axes (normalised)
//
// Parents come before children. Blocks of other types named by the caller (e.g. `optics`) are kept
// uninterpreted in Model::extra_blocks(). Every error names the file and the line.
#pragma once

#include <string>
#include <vector>

#include "pysim/multibody/model.hpp"

namespace pysim::multibody {

//! Parse description text; `source` names it in messages (a path or "<built-in ...>"). Throws DescriptionError.
Model parse_description(const std::string& text, const std::string& source,
                        const std::vector<std::string>& extra_block_types = {});

//! Read and parse a description file. Throws DescriptionError (line 0 when the file cannot be read).
Model load_description(const std::string& path, const std::vector<std::string>& extra_block_types = {});

//! Parse a list of numbers from an extra block entry, with the same messages as the loader.
std::vector<double> parse_numbers(const ExtraBlock::Entry& entry, const std::string& source,
                                  size_t expected_count);

}  // namespace pysim::multibody
