#include "formats/pmx.h"

#include <gtest/gtest.h>
