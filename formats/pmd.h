// pmd reader: being written (issue 2).
#pragma once
