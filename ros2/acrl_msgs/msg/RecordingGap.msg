string topic
uint64 first_missing
uint64 last_missing
uint64 missing
uint64 dropped_total
