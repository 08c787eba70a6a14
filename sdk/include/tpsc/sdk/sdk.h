// Everything a plugin author needs.
#pragma once
#include "tpsc/sdk/abi.h"
#include "tpsc/sdk/component.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/host_services.h"
#include "tpsc/sdk/params.h"
#include "tpsc/sdk/plugin.h"
#include "tpsc/sdk/pose_detector.h"
#include "tpsc/sdk/random.h"
#include "tpsc/sdk/region.h"
#include "tpsc/sdk/types.h"
