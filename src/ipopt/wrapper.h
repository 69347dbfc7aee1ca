#include <IpStdCInterface.h>
