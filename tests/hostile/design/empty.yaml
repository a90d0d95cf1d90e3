# expect: the task is empty
