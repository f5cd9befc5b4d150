name: aware
