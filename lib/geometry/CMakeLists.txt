# geometry module: sources registered below
