#include "formats/pmd.h"

#include <gtest/gtest.h>
