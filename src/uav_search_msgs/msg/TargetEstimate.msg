# The set estimate X_{i,j} of target j (paper Sec. III-B).
uint32 target_id
PolygonSet set
