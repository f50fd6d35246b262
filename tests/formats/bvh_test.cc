#include "formats/bvh.h"

#include <gtest/gtest.h>
