// flexjoint: the whole C++ core in one include.
#pragma once

#include "flexjoint/adsc.hpp"
#include "flexjoint/baselines.hpp"
#include "flexjoint/canonical.hpp"
#include "flexjoint/closed_loop.hpp"
#include "flexjoint/controller.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/flags.hpp"
#include "flexjoint/kfilters.hpp"
#include "flexjoint/lowpass.hpp"
#include "flexjoint/lqg.hpp"
#include "flexjoint/params.hpp"
#include "flexjoint/plant.hpp"
#include "flexjoint/signals.hpp"
#include "flexjoint/status.hpp"
#include "flexjoint/types.hpp"
#include "flexjoint/version.hpp"
