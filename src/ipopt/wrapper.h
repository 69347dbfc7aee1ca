#include <IpStdCInterface.h>
#include <dmumps_c.h>
