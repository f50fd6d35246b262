#include "formats/pmx.h"
