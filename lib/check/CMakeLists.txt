# check module: sources registered below
