#include "formats/bvh.h"
