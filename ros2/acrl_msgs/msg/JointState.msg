uint64 seq
uint64 t_origin_ns
uint64 t_pub_ns
uint32 flags
float64 theta
float64 target
uint32 misses
uint32 reserved
