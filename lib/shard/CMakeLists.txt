# shard module: sources registered below
