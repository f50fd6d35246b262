#include "formats/pmd.h"
